# Imports a .glb with Blender's glTF importer (run: blender -b --factory-startup --python THIS -- FILE) and
# prints one JSON line: armatures, bones, meshes and each action's length in seconds.
import json
import sys

import bpy
import numpy

# Debian's Blender 3.4 importer still spells `np.bool`, which numpy 1.24 removed.
if not hasattr(numpy, "bool"):
    numpy.bool = bool

path = sys.argv[sys.argv.index("--") + 1]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=path)
scene = bpy.context.scene
fps = scene.render.fps / scene.render.fps_base
armatures = [o for o in scene.objects if o.type == "ARMATURE"]
actions = [
    {"name": a.name, "start": a.frame_range[0], "end": a.frame_range[1],
     "seconds": (a.frame_range[1] - a.frame_range[0]) / fps}
    for a in bpy.data.actions
]
print("DANCEGRAPH " + json.dumps({
    "armatures": len(armatures),
    "bones": sum(len(a.data.bones) for a in armatures),
    "meshes": sum(1 for o in scene.objects if o.type == "MESH"),
    "fps": fps,
    "actions": actions,
}))
