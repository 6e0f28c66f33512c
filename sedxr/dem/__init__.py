"""The DEM-RANS grain-scale engine (Durán et al. 2012 model, paper Section 2).

>>> from sedxr import dem
>>> scene = dem.binary_collision(1.0, 0.8, normal_speed=1.0)   # doctest: +SKIP
>>> ds = dem.run(dem.sediment_bed(2.65, 20, 0.1, length=50, layers=8), 5.0,
...              sample_every=1.0)   # doctest: +SKIP
"""

from .lawwall import guo_julien_f, guo_julien_z0, terminal_velocity
from .params import FORCE_WEIGHTINGS, TANGENTIAL_LAWS, Params
from .protocol import cessation, kick_surface
from .runner import run
from .scene import (
    Scene,
    SimulationError,
    binary_collision,
    binary_restitution,
    fluid_column,
    layer_room,
    log_layer,
    sediment_bed,
    settling_grain,
)

__all__ = ["Scene", "Params", "SimulationError", "binary_collision", "binary_restitution", "settling_grain",
           "fluid_column", "layer_room", "log_layer", "sediment_bed", "run", "cessation", "kick_surface",
           "guo_julien_f", "guo_julien_z0", "terminal_velocity",
           "TANGENTIAL_LAWS", "FORCE_WEIGHTINGS"]
