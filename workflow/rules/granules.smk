rule detect_granules:
    """Granules from the liquid-bridge network of a granulate run's frame: component (zeta) or
    Leiden community (gamma) detection, with the bridge model the run was rendered with (its manifest)."""
    input:
        run=f"{RESULTS}/granulate/f{{fill}}_L{{liquid}}{{rep}}/run.complete.json",
    output:
        gsd=f"{RESULTS}/granules/{{frame}}/{{method}}_{{param}}/f{{fill}}_L{{liquid}}{{rep}}/gsd.csv",
    log:
        f"{LOGS}/granules/{{frame}}/{{method}}_{{param}}/f{{fill}}_L{{liquid}}{{rep}}.log",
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


rule granules_over_time:
    """The GSD of one network method in every frame of a granulate run (the wetted, unrotated start
    at revolution 0, the periodic dumps of simulation.dump_interval, the final state): when does it
    stop changing? over_time.csv (d10/d50/d90, free fines per frame), gsd_over_time.csv, over_time.png."""
    input:
        run=f"{RESULTS}/granulate/f{{fill}}_L{{liquid}}{{rep}}/run.complete.json",
    output:
        table=f"{RESULTS}/over_time/{{method}}_{{param}}/f{{fill}}_L{{liquid}}{{rep}}/over_time.csv",
    log:
        f"{LOGS}/over_time/{{method}}_{{param}}/f{{fill}}_L{{liquid}}{{rep}}.log",
    params:
        seed=STUDY["seed"],
        n_seeds=ANALYSIS["leiden_seeds"],
        backend=ANALYSIS["leiden_backend"],
        iterations=ANALYSIS["leiden_iterations"],
        weight=ANALYSIS["edge_weight"],
    shell:
        "granuflow granules $(dirname {input.run}) --frames : --method {wildcards.method}"
        " --param {wildcards.param} --seed {params.seed} --n-seeds {params.n_seeds} --backend {params.backend}"
        " --iterations {params.iterations} --weight {params.weight} --out $(dirname {output.table}) > {log} 2>&1"
