rule run_sieve:
    """Granulated state shaken on a stack of real mesh sieves; mass retained per aperture -> GSD."""
    input:
        run=f"{RESULTS}/granulate/f{{fill}}_L{{liquid}}{{rep}}/run.complete.json",
    output:
        gsd=f"{RESULTS}/sieve/f{{fill}}_L{{liquid}}{{rep}}/gsd.csv",
    log:
        attempt_log(f"{LOGS}/sieve/f{{fill}}_L{{liquid}}{{rep}}"),
    params:
        config=scene_hash("sieve"),
        launcher=LAUNCHER,
    threads: NP
    resources:
        **engine_resources("sieve"),
    shell:
        "(granuflow render \"$GRANUFLOW_CONFIG\" --scene sieve --fill {wildcards.fill} --replicate '{wildcards.rep}' --liquid {wildcards.liquid}"
        " --from $(dirname {input.run}) --out $(dirname {output.gsd})/deck --force"
        " && granuflow run $(dirname {output.gsd})/deck --np {threads} --launcher {params.launcher}"
        " && granuflow sieve $(dirname {output.gsd})/deck --out {output.gsd}) > {log} 2>&1"
