"""`python -m mjvar.presets`: the entry point of `mjvar.apps.presets`, where the app lives."""
import sys

from mjvar import moved_names

# mjvar 0.1's `from mjvar.presets import X`: X from where its code moved, with a DeprecationWarning
__getattr__ = moved_names("mjvar.presets", "mjvar.apps.presets")

if __name__ == "__main__":
    from mjvar.apps.presets import main
    sys.exit(main())
