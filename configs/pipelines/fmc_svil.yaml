# FMC-SVIL as in the paper: SVIO + the stereo bundle ATM (Case 3, Eq. 18-22,
# gate 0.1 m) + the global pose graph weighted 0.1 / 0.9 (Eq. 23).
# Run: fmc-svil run configs/pipelines/fmc_svil.yaml --data FLIGHT --out DIR
extends: defaults.yaml
atm: {estimator: bundle_stereo, stereo_gate_m: 0.1}
fusion:
  factors:
    - {type: relative_pose, source: svio, weight: {policy: fixed, value: 0.1}}
    - {type: absolute_pose, source: atm, weight: {policy: fixed, value: 0.9}, loss: {type: huber, scale: 1.0}}
