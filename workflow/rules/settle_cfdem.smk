rule check_settle_case:
    """The CFDEM settling case of a point, rendered and checked offline (OpenFOAM's tools, CFDEM's
    rules, the DEM deck run standalone); running it needs CFDEM (rule run_settle_case)."""
    input:
        run=f"{RESULTS}/granulate/f{{fill}}_L{{liquid}}/run.complete.json",
    output:
        check=f"{RESULTS}/settle-cfdem/f{{fill}}_L{{liquid}}/check.txt",
    log:
        f"{LOGS}/settle-cfdem/f{{fill}}_L{{liquid}}.check.log",
    params:
        config=scene_hash("settle", "cfdem"),
    shell:
        "(granuflow render \"$GRANUFLOW_CONFIG\" --scene settle --backend cfdem --fill {wildcards.fill}"
        " --liquid {wildcards.liquid} --from $(dirname {input.run}) --out $(dirname {output.check})/case --force"
        " && granuflow check-case $(dirname {output.check})/case > {output.check}.tmp"
        " && mv {output.check}.tmp {output.check}) > {log} 2>&1"
