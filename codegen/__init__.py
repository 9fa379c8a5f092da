"""Turn CasADi Functions into C, compile them, cache them by content, load them back.

Knows nothing of the platform: it takes :class:`casadi.Function` objects.
"""
