"""Retargeting FAPs onto a head's channels, without Blender: the immutable per-head :class:`Plan`
(:mod:`.plan`) with ``forward`` (FAP values -> shape-key weights and bone motion) and ``inverse``
(channels -> FAP values), the bounded least-squares key solver (:mod:`.solver`), the shape-key naming
conventions (:mod:`.conventions`), feature points proposed from a key set's motion (:mod:`.propose`)
and the closed-form rotation of a distance FAP (:mod:`.jaw`). Never imports ``bpy``.
"""
