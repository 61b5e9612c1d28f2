"""Examples on real data shipped with pinocal (``pinocal example NAME --out DIR``).

Each example is one module; its data, with their licence and attribution, are in ``data/``.
"""
