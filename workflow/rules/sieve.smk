rule run_sieve:
    """Granulated state shaken on a stack of real mesh sieves; mass retained per aperture -> GSD."""
    input:
        run=f"{RESULTS}/granulate/f{{fill}}_L{{liquid}}/run.complete.json",
    output:
        gsd=f"{RESULTS}/sieve/f{{fill}}_L{{liquid}}/gsd.csv",
    log:
        f"{LOGS}/sieve/f{{fill}}_L{{liquid}}.log",
    params:
        deck=lambda w: f"{RESULTS}/sieve/f{w.fill}_L{w.liquid}/deck",
        source=lambda w: f"{RESULTS}/granulate/f{w.fill}_L{w.liquid}",
        config=section_hash("seed", "material", "liquid", "simulation", "sieve"),
        cfg=CFG,
        launcher=LAUNCHER,
    threads: NP
    resources:
        tasks=NP,
    shell:
        "(granuflow render {params.cfg} --scene sieve --fill {wildcards.fill} --liquid {wildcards.liquid}"
        " --from {params.source} --out {params.deck}"
        " && granuflow run {params.deck} --np {threads} --launcher {params.launcher}"
        " && granuflow sieve {params.deck} --out {output.gsd}) > {log} 2>&1"
