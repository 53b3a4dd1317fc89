"""The scalejam explorer: a viser web app over ``scalejam_core``.

``scalejam serve`` or ``python -m app`` starts it. Importing this package does not import
viser; ``app.server`` does.
"""
