"""`python -m mjvar.train`: the entry point of `mjvar.apps.train`, where the app lives."""
import os
import sys

from mjvar import moved_names

# mjvar 0.1's `from mjvar.train import X`: X from where its code moved, with a DeprecationWarning
__getattr__ = moved_names("mjvar.train", "mjvar.apps.train", "mjvar.config")

if __name__ == "__main__":
    # nothing here renders: without a display, letting dm_control probe GLFW (on the imports)
    # only prints a warning
    os.environ.setdefault("MUJOCO_GL", "disable")
    # the command line first (about a second), then the trainer's imports (torch, MuJoCo,
    # dm_control: several seconds), so a refused command does not wait for them
    from mjvar.apps.preflight import preflight
    sys.argv += preflight(sys.argv[1:])
    from mjvar.apps.train import main
    sys.exit(main(checked=True))
