# SVIO alone (the paper's SVIO rows of Table 5): no tags, no global graph, so
# no world frame; the local trajectory is evaluated aligned at its first pose.
extends: defaults.yaml
atm: null
fusion: null
