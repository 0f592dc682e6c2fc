# Seed 000 (§3.4, Figs. 12-14): stability of the rigid rotor with raw PD (no recollocation)
# over the axial position of sensor plane d and the rotor speed.  The zero contour of the
# largest real part is the stability border; moving sensor d from its bearing (z = 0.3608 m)
# towards the centre, the loop turns unstable at delta = 0.302 m (z = 0.0588 m), as
# `amb analyze rigid_seed000 --set controller.input=raw --sensor-border 1` finds.
base:
  config: rigid_seed000
  set:
    controller.input: raw
    sensors.positions: [-0.5412, 0.3608]   # sensor c at bearing a, d moved (parameter)
parameters:
  sensors.positions[1]: {grid: "0.0:0.12:13"}   # z of sensor plane d [m]
  rotor.speed: {grid: "0:3000:4"}              # Omega [rad/s]
controllers: [pd]
metrics: [stability]
chunk_size: 8
