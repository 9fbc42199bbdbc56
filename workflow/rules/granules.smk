rule detect_granules:
    """Granules from the liquid-bridge network of a granulate run's frame: component (zeta) or
    Leiden community (gamma) detection, with the bridge model the run was rendered with (its manifest)."""
    input:
        run=f"{RESULTS}/granulate/f{{fill}}_L{{liquid}}/run.complete.json",
    output:
        gsd=f"{RESULTS}/granules/{{frame}}/{{method}}_{{param}}/f{{fill}}_L{{liquid}}/gsd.csv",
    log:
        f"{LOGS}/granules/{{frame}}/{{method}}_{{param}}/f{{fill}}_L{{liquid}}.log",
    params:
        seed=STUDY["seed"],
        n_seeds=ANALYSIS["leiden_seeds"],
        backend=ANALYSIS["leiden_backend"],
        iterations=ANALYSIS["leiden_iterations"],
        weight=ANALYSIS["edge_weight"],
    shell:
        "granuflow granules $(dirname {input.run}) --frame {wildcards.frame} --method {wildcards.method}"
        " --param {wildcards.param} --seed {params.seed} --n-seeds {params.n_seeds} --backend {params.backend}"
        " --iterations {params.iterations} --weight {params.weight} --vtk --out $(dirname {output.gsd}) > {log} 2>&1"
