"""Off-screen rendering: GL back-end choice, the tracking camera and frames (`camera`),
videos and TensorBoard GIFs (`video`), training's periodic clips (`clips`).

`python -m mjvar.render` runs the render app (`mjvar.apps.render`, see `__main__`).
"""
