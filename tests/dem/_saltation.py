"""The saltation scene of the slow statistical tests: s = 2000, Ga = 10, L = 200 d, kicked start."""

from sedxr import dem


def saltation_scene(layers=10, theta=0.0105, **params):
    """Kicked start at Θ = 0.02 for 40 t (k_n = 3e4, fluid every 6 steps, ``params`` on top),
    then 30 t at ``theta``."""
    p = dem.Params(**({"kn": 30000.0, "fluid_interval": 6} | params))
    sc = dem.sediment_bed(2000.0, 10.0, 0.02, length=200, layers=layers, params=p)
    dem.kick_surface(sc, 6.0)
    dem.run(sc, 40.0, sample_every=2.0, progress=False)
    sc.set_theta(theta)
    dem.run(sc, 30.0, sample_every=2.0, progress=False)
    return sc
