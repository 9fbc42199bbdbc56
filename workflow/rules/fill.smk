rule run_fill:
    """Dry bed inserted and settled in the drum; shared by every liquid content."""
    output:
        f"{RESULTS}/fill/f{{fill}}/run.complete.json",
    log:
        f"{LOGS}/fill/f{{fill}}.log",
    params:
        deck=lambda w: f"{RESULTS}/fill/f{w.fill}",
        config=section_hash("seed", "drum", "particles", "material", "simulation"),
    threads: NP
    resources:
        tasks=NP,
    shell:
        "(granuflow render {CFG} --scene fill --fill {wildcards.fill} --out {params.deck}"
        " && granuflow run {params.deck} --np {threads} --launcher {LAUNCHER}) > {log} 2>&1"
