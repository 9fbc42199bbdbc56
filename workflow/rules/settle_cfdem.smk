rule check_settle_case:
    """The CFDEM settling case of a point, rendered and checked offline (OpenFOAM's tools, CFDEM's
    rules, the DEM deck run standalone); running it needs CFDEM (rule run_settle_case)."""
    input:
        run=f"{RESULTS}/granulate/f{{fill}}_L{{liquid}}{{rep}}/run.complete.json",
    output:
        check=f"{RESULTS}/settle-cfdem/f{{fill}}_L{{liquid}}{{rep}}/check.txt",
    log:
        attempt_log(f"{LOGS}/settle-cfdem/f{{fill}}_L{{liquid}}{{rep}}.check"),
    params:
        config=scene_hash("settle", "cfdem"),
    resources:
        tasks=1,
        cpus_per_task=1,
    shell:
        "(granuflow render \"$GRANUFLOW_CONFIG\" --scene settle --backend cfdem --fill {wildcards.fill} --replicate '{wildcards.rep}'"
        " --liquid {wildcards.liquid} --from $(dirname {input.run}) --out $(dirname {output.check})/case --force"
        " && granuflow check-case $(dirname {output.check})/case > {output.check}.tmp"
        " && mv {output.check}.tmp {output.check}) > {log} 2>&1"


rule run_settle_case:
    """Where CFDEM is installed (cfdemSolverPiso on PATH): run a point's checked case and turn its
    frames into the settling GSD (method settle, param cfdem). Not part of `all`: ask for it with
    `snakemake cfdem_settling` (every point) or one results/<name>/settle-cfdem/f<f>_L<L>/gsd.csv."""
    input:
        check=f"{RESULTS}/settle-cfdem/f{{fill}}_L{{liquid}}{{rep}}/check.txt",
    output:
        gsd=f"{RESULTS}/settle-cfdem/f{{fill}}_L{{liquid}}{{rep}}/gsd.csv",
    log:
        f"{LOGS}/settle-cfdem/f{{fill}}_L{{liquid}}{{rep}}.run.log",
    threads: STUDY["settle"]["ranks"]
    resources:
        tasks=STUDY["settle"]["ranks"],
    shell:
        "(command -v cfdemSolverPiso || {{ echo 'cfdemSolverPiso is not on PATH: this target needs CFDEM'; exit 1; }}"
        " && bash $(dirname {input.check})/case/Allrun.sh"
        " && granuflow settle $(dirname {input.check})/case --out {output.gsd}) > {log} 2>&1"


rule cfdem_settling:
    """Every point's CFDEM settling GSD (needs CFDEM; see run_settle_case)."""
    input:
        expand(f"{RESULTS}/settle-cfdem/f{{fill}}_L{{liquid}}{{rep}}/gsd.csv", fill=FILLS, liquid=LIQUIDS, rep=REPS),
