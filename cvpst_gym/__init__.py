"""cvpst-gym: the CVPST vehicle of Lu (1998) as a simulator and Gymnasium environments."""

__version__ = "0.1.0"
