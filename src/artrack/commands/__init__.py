"""Command modules of the ``artrack`` CLI; each exposes ``register(app)``.

Modules import their heavy dependencies inside the command functions so that
``artrack --help`` stays fast.
"""
