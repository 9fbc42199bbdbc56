rule run_settle:
    """Granulated state settling in a still-water column (scene `settle`, default backend liggghts:
    LIGGGHTS coupled to the embedded coarse-grid fluid, one rank); bridge-network granules in the
    last frame before the first granule reaches the floor -> GSD (method settle)."""
    input:
        run=f"{RESULTS}/granulate/f{{fill}}_L{{liquid}}{{rep}}/run.complete.json",
    output:
        gsd=f"{RESULTS}/settle/f{{fill}}_L{{liquid}}{{rep}}/gsd.csv",
    log:
        attempt_log(f"{LOGS}/settle/f{{fill}}_L{{liquid}}{{rep}}"),
    params:
        config=scene_hash("settle", "liggghts"),
    threads: 1
    resources:
        **engine_resources("settle"),
    shell:
        "(granuflow render \"$GRANUFLOW_CONFIG\" --scene settle --backend liggghts --fill {wildcards.fill} --replicate '{wildcards.rep}' --liquid {wildcards.liquid}"
        " --from $(dirname {input.run}) --out $(dirname {output.gsd})/deck --force"
        " && granuflow run $(dirname {output.gsd})/deck --np 1"
        " && granuflow settle $(dirname {output.gsd})/deck --out {output.gsd}) > {log} 2>&1"
