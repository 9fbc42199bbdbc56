rule make_report:
    """Method comparison across the sweep: summary.csv (d10/d50/d90, KS/W1 vs sieving) and GSD figures."""
    input:
        network=network_gsds(),
        sieve=expand(f"{RESULTS}/sieve/f{{fill}}_L{{liquid}}/gsd.csv", fill=FILLS, liquid=LIQUIDS),
    output:
        summary=f"{RESULTS}/report/summary.csv",
    log:
        f"{LOGS}/report.log",
    params:
        results=RESULTS,
        out=f"{RESULTS}/report",
    shell:
        "granuflow report {params.results} --out {params.out} > {log} 2>&1"
