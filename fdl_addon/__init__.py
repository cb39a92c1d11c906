"""fdl_addon: animate MPEG-4 shape-keyed heads in Blender from FDL (Face Description Language).

Importing this package does not import ``bpy``: ``fdl_addon.engine`` runs anywhere. Blender calls
:func:`register` / :func:`unregister`, which load the Blender layer lazily.
"""


def register():
    from . import blender

    blender.register()


def unregister():
    from . import blender

    blender.unregister()
