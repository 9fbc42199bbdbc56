# granuflow: wet drum granulation sweep (fill level x liquid content), run with
#   snakemake --cores 2                                   (the study, config/config.yaml)
#   snakemake --cores 2 --configfile config/smoke.yaml    (tiny smoke case)
#   snakemake --profile workflow/profiles/slurm           (SLURM)
# Rules call the granuflow CLI; nothing here a user could not run by hand.
from snakemake.utils import min_version

min_version("8.0")


configfile: "config/config.yaml"


include: "workflow/rules/common.smk"


envvars:
    "GRANUFLOW_CONFIG",  # set by common.smk: the config file every render reads


include: "workflow/rules/fill.smk"
include: "workflow/rules/granulate.smk"
include: "workflow/rules/granules.smk"
include: "workflow/rules/sieve.smk"
include: "workflow/rules/settle.smk"
include: "workflow/rules/settle_cfdem.smk"
include: "workflow/rules/report.smk"


rule all:
    input:
        granulated=expand(f"{RESULTS}/granulate/f{{fill}}_L{{liquid}}{{rep}}/run.complete.json", fill=FILLS, liquid=LIQUIDS, rep=REPS),
        network=network_gsds(),
        over_time=over_time_tables(),
        sieve=sieve_gsds(),
        settle=settle_gsds(),
        settle_cases=expand(f"{RESULTS}/settle-cfdem/f{{fill}}_L{{liquid}}{{rep}}/check.txt", fill=FILLS, liquid=LIQUIDS, rep=REPS),
        report=f"{RESULTS}/report/summary.csv",
