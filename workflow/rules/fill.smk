rule run_fill:
    """Dry bed inserted and settled in the drum; shared by every liquid content."""
    output:
        f"{RESULTS}/fill/f{{fill}}/run.complete.json",
    log:
        f"{LOGS}/fill/f{{fill}}.log",
    params:
        deck=lambda w: f"{RESULTS}/fill/f{w.fill}",
        config=section_hash("seed", "drum", "particles", "material", "simulation"),
        cfg=CFG,
        launcher=LAUNCHER,
    threads: NP
    resources:
        tasks=NP,
    shell:
        "(granuflow render {params.cfg} --scene fill --fill {wildcards.fill} --out {params.deck}"
        " && granuflow run {params.deck} --np {threads} --launcher {params.launcher}) > {log} 2>&1"
