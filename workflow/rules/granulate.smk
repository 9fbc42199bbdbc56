rule run_granulate:
    """Seeds wetted with liquid content L, drum rotated; writes start and end states."""
    input:
        fill=f"{RESULTS}/fill/f{{fill}}/run.complete.json",
    output:
        f"{RESULTS}/granulate/f{{fill}}_L{{liquid}}/run.complete.json",
    log:
        f"{LOGS}/granulate/f{{fill}}_L{{liquid}}.log",
    params:
        deck=lambda w: f"{RESULTS}/granulate/f{w.fill}_L{w.liquid}",
        source=lambda w: f"{RESULTS}/fill/f{w.fill}",
        config=section_hash("seed", "drum", "particles", "material", "liquid", "simulation"),
        cfg=CFG,
        launcher=LAUNCHER,
    threads: NP
    resources:
        tasks=NP,
    shell:
        "(granuflow render {params.cfg} --scene granulate --fill {wildcards.fill} --liquid {wildcards.liquid}"
        " --from {params.source} --out {params.deck}"
        " && granuflow run {params.deck} --np {threads} --launcher {params.launcher}) > {log} 2>&1"
