"""`python -m mjvar.render`: the render app, `mjvar.apps.render`."""
import sys

if __name__ == "__main__":
    from mjvar.apps.render import main
    sys.exit(main())
