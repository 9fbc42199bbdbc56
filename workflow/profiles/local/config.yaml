# Local runs: all cores, keep going past a failed point, print the shell commands.
cores: all
keep-going: true
printshellcmds: true
rerun-incomplete: true
# What re-runs a finished job: its inputs and its params (each rule's params hold the hash of the config
# keys its scene reads). Not an edit of a rule's code: a new flag in a shell command must not re-run hours.
rerun-triggers: [mtime, params, input]
