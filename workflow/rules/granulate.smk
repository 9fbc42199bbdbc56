rule run_granulate:
    """Seeds wetted with liquid content L, drum rotated; writes start and end states."""
    input:
        fill=f"{RESULTS}/fill/f{{fill}}{{rep}}/run.complete.json",
    output:
        f"{RESULTS}/granulate/f{{fill}}_L{{liquid}}{{rep}}/run.complete.json",
    log:
        attempt_log(f"{LOGS}/granulate/f{{fill}}_L{{liquid}}{{rep}}"),
    params:
        config=scene_hash("granulate"),
        launcher=LAUNCHER,
    threads: NP
    resources:
        **engine_resources("granulate"),
    shell:
        "(granuflow render \"$GRANUFLOW_CONFIG\" --scene granulate --fill {wildcards.fill} --replicate '{wildcards.rep}' --liquid {wildcards.liquid}"
        " --from $(dirname {input.fill}) --out $(dirname {output})"
        " && granuflow run $(dirname {output}) --np {threads} --launcher {params.launcher}) > {log} 2>&1"
