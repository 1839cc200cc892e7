"""`python -m mjvar.presets`: the entry point of `mjvar.apps.presets`, where the app lives."""
import sys

if __name__ == "__main__":
    from mjvar.apps.presets import main
    sys.exit(main())
