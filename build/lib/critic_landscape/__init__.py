"""critic-landscape: critic match loss landscapes of online actor-critic controllers.

Reproduces Liu, Guo, Gill (Acta Astronautica 2026): ADHDP trained online on cart-pole and
spacecraft attitude control, critic weights recorded per episode, and the critic match loss
evaluated over a 2-D plane through weight space.
"""

__version__ = "0.1.0"


class CriticLandscapeError(ValueError):
    """A user-facing error: bad configuration, bad input file, bad argument."""
