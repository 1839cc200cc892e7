# Sourced by ray.sh and slurm.sh: what both clusters' scripts need of the shell.
#   alive PIDFILE        true when the process whose PID the file holds is running
#   short_dir NAME       /tmp/mjvar-NAME-<checksum of $state>: a folder of this cluster's own
#                        outside the checkout, where a path under the checkout cannot be
#                        used (too long for a socket, closed to a daemon's user); named after
#                        the state folder, so `start` and `stop` find the same one
alive() { [ -f "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }
short_dir() { echo "/tmp/mjvar-$1-$(printf %s "$state" | cksum | cut -d' ' -f1)"; }
