rule make_report:
    """Method comparison across the sweep: summary.csv (d10/d50/d90, KS/W1 vs sieving) and GSD figures,
    from exactly the GSDs this sweep lists (each read with its own record)."""
    input:
        network=network_gsds(),
        sieve=sieve_gsds(),
        settle=settle_gsds(),
    output:
        summary=f"{RESULTS}/report/summary.csv",
        best_fit=f"{RESULTS}/report/best_fit.csv",
    log:
        f"{LOGS}/report.log",
    shell:
        "granuflow report {input} --out $(dirname {output.summary}) > {log} 2>&1"


rule claims:
    """The study's claims at their minimum cost: every point's granulation and network GSDs (all
    replicates), sieving and settling at the claim points (common.smk: claim_points), one report."""
    input:
        network=network_gsds(),
        physical=claim_gsds(),
    output:
        summary=f"{RESULTS}/claims/summary.csv",
        best_fit=f"{RESULTS}/claims/best_fit.csv",
    log:
        f"{LOGS}/claims.log",
    shell:
        "granuflow report {input} --out $(dirname {output.summary}) > {log} 2>&1"
