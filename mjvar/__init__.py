"""mjvar: morphological variation in evolutionary robotics, on MuJoCo."""
__version__ = "0.1.0"
