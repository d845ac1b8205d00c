# The paper's fusion module (Sec. 3.4) for `fmc-svil fuse` and the fusion
# benchmark: the shared defaults (weights 0.1 / 0.9, Eq. 23).
extends: defaults.yaml
