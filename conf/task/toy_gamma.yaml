# Thesis Figure 3.3: 2-D quadratic reward with a circular discontinuity; activations have no effect.
name: toy_gamma
optimum: [2.0, 2.0]
target_mean: [-1.0, -1.0]
target_std: 0.3
disc_center: [0.5, 0.5]
disc_radius: 0.8
disc_penalty: 4.0
init_std: 2.0
