# Local runs: all cores, keep going past a failed point, print the shell commands.
cores: all
keep-going: true
printshellcmds: true
rerun-incomplete: true
