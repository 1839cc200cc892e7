"""`python -m mjvar.report`: the entry point of `mjvar.apps.report`, where the app lives."""
import os
import sys

from mjvar import moved_names

# mjvar 0.1's `from mjvar.report import X`: X from where its code moved, with a DeprecationWarning
__getattr__ = moved_names("mjvar.report", "mjvar.apps.report")

if __name__ == "__main__":
    # nothing here renders: without a display, letting dm_control probe GLFW (on the imports)
    # only prints a warning
    os.environ.setdefault("MUJOCO_GL", "disable")
    from mjvar.apps.report import main
    sys.exit(main())
