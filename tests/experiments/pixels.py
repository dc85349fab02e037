"""Figures as pixels, for the tests that tell a drawn figure from a blank one."""

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg


def pixels(fig, dpi=25):
    """RGB array (float, 0-255) of ``fig`` rendered by Agg at a low resolution without its layout engine:
    enough to tell blank from drawn (constrained layout was most of the rendering time)."""
    old, engine = fig.get_dpi(), fig.get_layout_engine()
    fig.set_dpi(dpi)
    fig.set_layout_engine("none")
    try:
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[..., :3].astype(float)
    finally:
        fig.set_dpi(old)
        fig.set_layout_engine(engine)
