rule detect_granules:
    """Granules from the liquid-bridge network: component (zeta) or Leiden community (gamma) detection."""
    input:
        run=f"{RESULTS}/granulate/f{{fill}}_L{{liquid}}/run.complete.json",
    output:
        gsd=f"{RESULTS}/granules/{{frame}}/{{method}}_{{param}}/f{{fill}}_L{{liquid}}/gsd.csv",
    log:
        f"{LOGS}/granules/{{frame}}/{{method}}_{{param}}/f{{fill}}_L{{liquid}}.log",
    params:
        post=lambda w: f"{RESULTS}/granulate/f{w.fill}_L{w.liquid}/post",
        out=lambda w: f"{RESULTS}/granules/{w.frame}/{w.method}_{w.param}/f{w.fill}_L{w.liquid}",
        knob=lambda w: f"--zeta {w.param}" if w.method == "component" else (
            f"--resolution {w.param} --n-seeds {STUDY['analysis']['leiden_seeds']}"
            f" --backend {STUDY['analysis']['leiden_backend']}"
            f" --iterations {STUDY['analysis']['leiden_iterations']}"),
        model=model_flags(),
        seed=STUDY["seed"],
    shell:
        "granuflow granules {params.post}/{wildcards.frame}.atoms --pairs {params.post}/{wildcards.frame}.pairs"
        " --method {wildcards.method} {params.knob} --seed {params.seed} {params.model} --vtk"
        " --out {params.out} > {log} 2>&1"
