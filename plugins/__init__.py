"""fmkernel's built-in plugins (installed as the package ``fmkernel_plugins``).

Each module is registered through the ``fmkernel`` entry-point group, exactly as a third-party
plugin would be.
"""
