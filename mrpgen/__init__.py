"""mrpgen: symbolic code generation for the self-calibration of redundantly actuated PKM."""

__version__ = "0.1.0"
