"""cvpst-gym: the CVPST vehicle of Lu (1998) as a simulator and Gymnasium environments."""

__version__ = "0.1.0"

from cvpst_gym import envs as _envs  # noqa: E402,F401  (registers cvpst_gym/Accel-v0, EcoAccel-v0)
