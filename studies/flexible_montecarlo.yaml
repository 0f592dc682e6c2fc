# Seed 002 flexible rotor: Monte Carlo of the bearing coefficients k_s, k_i (+-10 %, Latin
# hypercube) and the unbalance phase (uniform), comparing PD, LQR and SMC on the same draws.
# Per draw: an in-process closed-loop run at 5750 rpm with the unbalance of the config (ISO
# 14839-2 zone of the bearing peak) and the model's ISO 14839-3 sensitivity peak and zone.
# The PD gains are those of the nominal k_s / k_i (fixed below); LQR and SMC are designed
# on each draw's model.  Small for the tests: raise samples for a real study.
base:
  config: flexible_seed002
  set:
    controller.k_p: 3130.7      # 1.5 k_s / k_i of the nominal coefficients [A/m]
    controller.k_d: 3.1307      # 0.001 k_p [A s/m]
parameters:
  bearings.k_s: {latin_hypercube: {low: 1.44725e+5, high: 1.76886e+5}}   # [N/m]
  bearings.k_i: {latin_hypercube: {low: 69.3416, high: 84.7508}}          # [N/A]
  unbalance.phase: {uniform: {low: 0.0, high: 360.0}}                     # [deg]
samples: 2
seed: 2
controllers: [pd, lqr, smc]
metrics:
  - {name: closed_loop, duration: 0.02}
  - {name: sensitivity, step: 20.0}
chunk_size: 2
