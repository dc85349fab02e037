# Thesis Figure 3.2: a 7 x 7 grid of equal Gaussian bumps (all optima equally good); the bump under pi_d
# (upper left) is removed; a wide initial policy centred on the plot; activations have no effect.
name: toy_multimodal
grid_size: 7
spacing: 1.0
grid_origin: [-3.0, -3.0]
width: 0.2
height: 1.0
target_mean: [-2.0, 2.0]
target_std: 0.6
init_mean: [0.0, 0.0]
init_std: 3.0
