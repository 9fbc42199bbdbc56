rule run_fill:
    """Dry bed inserted and settled in the drum; shared by every liquid content."""
    output:
        f"{RESULTS}/fill/f{{fill}}{{rep}}/run.complete.json",
    log:
        attempt_log(f"{LOGS}/fill/f{{fill}}{{rep}}"),
    params:
        config=scene_hash("fill"),
        launcher=LAUNCHER,
    threads: NP
    resources:
        **engine_resources("fill"),
    shell:
        "(granuflow render \"$GRANUFLOW_CONFIG\" --scene fill --fill {wildcards.fill} --replicate '{wildcards.rep}' --out $(dirname {output})"
        " && granuflow run $(dirname {output}) --np {threads} --launcher {params.launcher}) > {log} 2>&1"
