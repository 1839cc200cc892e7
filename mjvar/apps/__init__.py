"""The entry points (`python -m mjvar.<name>`: train, evaluate, render, report, bench,
fidelity, presets), their shared command-line convention (`cli`), training's checks
before compute (`preflight`) and the cluster job watcher (`cluster`)."""
