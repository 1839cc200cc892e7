"""`python -m mjvar.view`: the entry point of `mjvar.apps.view`, where the app lives."""
import sys

if __name__ == "__main__":
    from mjvar.apps.view import main
    sys.exit(main())
