# Imports a GLB with Blender's own glTF importer and prints, as one line
# "JSON:{...}", what Blender made of it: the armature's bones, the actions, the
# skinned meshes, and each bone's head in world space (Blender's Z-up axes) at
# the given frames. Used by tests/app/retarget_cli_test.cpp.
# Usage: blender -b --factory-startup --python blender_pose.py -- FILE.glb F1,F2,...
import json
import sys

import numpy

# Debian 12's Blender 3.4 importer still says numpy.bool, which NumPy 1.24 removed.
if not hasattr(numpy, "bool"):
    numpy.bool = bool

import bpy  # noqa: E402

file, frames = sys.argv[sys.argv.index("--") + 1:][:2]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=file)
armatures = [o for o in bpy.data.objects if o.type == "ARMATURE"]
out = {
    "fps": bpy.context.scene.render.fps,
    "armatures": len(armatures),
    "actions": [{"name": a.name, "range": list(a.frame_range)} for a in bpy.data.actions],
    "skinned_meshes": [o.name for o in bpy.data.objects
                       if o.type == "MESH" and any(m.type == "ARMATURE" for m in o.modifiers)],
    "bones": [],
    "heads": {},
}
if armatures:
    arm = armatures[0]
    out["bones"] = [b.name for b in arm.pose.bones]
    for f in [int(x) for x in frames.split(",")]:
        bpy.context.scene.frame_set(f)
        out["heads"][str(f)] = {b.name: list(arm.matrix_world @ b.head) for b in arm.pose.bones}
print("JSON:" + json.dumps(out))
