"""`python -m mjvar.checkpoint convert`: the converter of old checkpoints and controller
files, `mjvar.store.checkpoint`, where the file formats live."""
import os
import sys

from mjvar import moved_names

# mjvar 0.1's `from mjvar.checkpoint import X`: X from where its code moved, with a DeprecationWarning
__getattr__ = moved_names("mjvar.checkpoint", "mjvar.store.checkpoint")

if __name__ == "__main__":
    # nothing here renders: without a display, letting dm_control probe GLFW (on the imports)
    # only prints a warning
    os.environ.setdefault("MUJOCO_GL", "disable")
    from mjvar.store.checkpoint import main
    sys.exit(main())
