"""The names of the recording formats pcpg reads, in a module of their own.

The command line builds its ``--format`` help from them at every start, and the loaders
(:mod:`pcpg.loaders`) take them as ``format=``: kept apart from the loaders, so that naming a
format loads no parser, no numpy and no scipy.
"""

from __future__ import annotations

__all__ = ["FORMATS", "FORMAT_ALIASES"]

#: The formats :func:`pcpg.load_demonstration` reads (``format=`` and ``--format``).
FORMATS = ("msr3d", "kinect", "positions", "bvh", "trc", "qualisys", "c3d", "angles")
#: Other names ``format=`` and ``--format`` take (None: detect the format).
FORMAT_ALIASES = {"real3d": "msr3d", "msr": "msr3d", "kinect_v1": "kinect", "kinect-v1": "kinect", "csv": None,
                  "qtm": "qualisys", "tsv": "qualisys"}
