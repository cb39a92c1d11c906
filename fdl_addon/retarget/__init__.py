"""Retargeting FAPs onto a head's channels, without Blender: the immutable per-head :class:`Plan`
(:mod:`.plan`) with ``forward`` (FAP values -> shape-key weights and bone motion) and ``inverse``
(channels -> FAP values), key sets measured or tabled (:mod:`.keyset`) and their bounded
least-squares solver (:mod:`.solver`), the shape-key naming conventions (:mod:`.conventions`),
feature points proposed from key motion or mesh shape (:mod:`.propose`), the closed-form rotation of
a distance FAP (:mod:`.jaw`) and bone quaternions (:mod:`.quat`). Never imports ``bpy``.
"""
