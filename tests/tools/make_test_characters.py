# Makes the test characters of tests/data/characters/ from the in-repo
# RiggedFigure (tests/data/real/gltf/RiggedFigure_blender_reexport.glb, CC BY 4.0,
# Cesium), one per way third-party exports differ from our own files:
#   scaled_armature.glb  the armature object scaled 0.01 with bones, mesh and the
#                        walk's bone locations in centimetres (Mixamo's usual
#                        export), made in Blender;
#   two_skins.glb        the mesh split in Blender into an upper and a lower body,
#                        then each given its own skin over only the joints it uses
#                        (Blender's exporter shares one skin per armature);
#   extra_nodes.glb      non-joint nodes between joints (a socket node with its own
#                        rotation, translation and uniform scale 0.5 above each
#                        upper arm and each shin; the children compensate);
#   leaf_joints.glb      toe bones added in Blender beyond each foot joint (on the
#                        ankle-to-foot line), weighted to the front of the foot; the walk kept, and the channels of the
#                        left toe and left hand dropped (exporters that skip
#                        constant channels), so weighted leaves without keys remain.
# Run once, by hand, when they need to change (about 5 s):
#   blender -b --factory-startup --python-exit-code 1 --python tests/tools/make_test_characters.py -- \
#     tests/data/real/gltf/RiggedFigure_blender_reexport.glb tests/data/characters
# Blender 3.4 (Debian 12). The post-processing edits the GLB's JSON and binary
# chunk directly, in plain Python.
import json
import os
import struct
import sys

import numpy

if not hasattr(numpy, "bool"):  # Blender 3.4's glTF importer still says numpy.bool
    numpy.bool = bool

import bpy  # noqa: E402
from mathutils import Matrix, Quaternion, Vector  # noqa: E402

source, out_dir = sys.argv[sys.argv.index("--") + 1:][:2]
os.makedirs(out_dir, exist_ok=True)


# --- Blender -----------------------------------------------------------------

def load():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=source)
    arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
    meshes = [o for o in bpy.data.objects if o.type == "MESH"]
    return arm, meshes


def export(path, animations):
    bpy.ops.export_scene.gltf(filepath=path, export_format="GLB", export_animations=animations, export_skins=True,
                              export_yup=True)


def drop_animation(arm):
    if arm.animation_data:
        arm.animation_data.action = None
    for action in list(bpy.data.actions):
        bpy.data.actions.remove(action)
    for pb in arm.pose.bones:
        pb.matrix_basis = Matrix.Identity(4)


def edit(arm):
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="EDIT")
    return arm.data.edit_bones


def scaled_armature(path):
    arm, meshes = load()
    # The walk is kept: bone locations are in the armature's units, so they scale too.
    for action in bpy.data.actions:
        for fc in action.fcurves:
            if fc.data_path.endswith(".location"):
                for key in fc.keyframe_points:
                    key.co.y *= 100.0
                    key.handle_left.y *= 100.0
                    key.handle_right.y *= 100.0
    for eb in edit(arm):
        eb.head *= 100.0
        eb.tail *= 100.0
    bpy.ops.object.mode_set(mode="OBJECT")
    for m in meshes:
        # The mesh's vertices in the armature's space, scaled by 100 there.
        arm_from_mesh = arm.matrix_world.inverted() @ m.matrix_world
        m.data.transform(arm_from_mesh.inverted() @ Matrix.Scale(100.0, 4) @ arm_from_mesh)
    arm.scale = arm.scale * 0.01
    export(path, animations=True)


UPPER = {"torso_joint_2", "torso_joint_3", "neck_joint_1", "neck_joint_2", "arm_joint_L_1", "arm_joint_L_2",
         "arm_joint_L_3", "arm_joint_R_1", "arm_joint_R_2", "arm_joint_R_3"}
LOWER = {"torso_joint_1", "leg_joint_L_1", "leg_joint_L_2", "leg_joint_L_3", "leg_joint_L_5", "leg_joint_R_1",
         "leg_joint_R_2", "leg_joint_R_3", "leg_joint_R_5"}


def two_meshes(path):
    arm, meshes = load()
    drop_animation(arm)
    m = meshes[0]
    bpy.context.view_layer.objects.active = m
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="DESELECT")
    bpy.ops.object.mode_set(mode="OBJECT")
    # A face goes to the upper body when most of its vertices' strongest bone is an upper-body one.
    names = {g.index: g.name for g in m.vertex_groups}
    def upper(v):
        best = max(m.data.vertices[v].groups, key=lambda g: g.weight, default=None)
        return best is not None and names[best.group] in UPPER
    for poly in m.data.polygons:
        poly.select = 2 * sum(upper(v) for v in poly.vertices) > len(poly.vertices)
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.separate(type="SELECTED")
    bpy.ops.object.mode_set(mode="OBJECT")
    parts = [o for o in bpy.data.objects if o.type == "MESH"]
    assert len(parts) == 2, parts
    for o in parts:
        o.name = "Upper" if o != m else "Lower"
    export(path, animations=False)


def leaf_bones(path):
    arm, meshes = load()
    bones = edit(arm)
    for side in "LR":
        # The toe continues the ankle-to-foot line, beyond the foot joint.
        foot, ankle = bones["leg_joint_%s_5" % side], bones["leg_joint_%s_3" % side]
        along = foot.head - ankle.head
        toe = bones.new("toe_%s" % side)
        toe.head = foot.head + 0.4 * along
        toe.tail = toe.head + 0.3 * along
        toe.parent = foot
    bpy.ops.object.mode_set(mode="OBJECT")
    m = meshes[0]
    for side in "LR":
        foot = arm.data.bones["leg_joint_%s_5" % side]
        ankle = arm.data.bones["leg_joint_%s_3" % side]
        head = arm.matrix_world @ foot.head_local
        along = head - arm.matrix_world @ ankle.head_local
        group = m.vertex_groups.new(name="toe_%s" % side)
        foot_group = m.vertex_groups.get("leg_joint_%s_5" % side)
        for v in m.data.vertices:
            p = m.matrix_world @ v.co
            if foot_group is None or not any(g.group == foot_group.index and g.weight > 0 for g in v.groups):
                continue
            if (p - head).dot(along) / along.length_squared > 0.2:  # the front of the foot
                group.add([v.index], 1.0, "REPLACE")
                foot_group.add([v.index], 0.0, "REPLACE")
    export(path, animations=True)


# --- GLB post-processing ---------------------------------------------------------

def read_glb(path):
    data = open(path, "rb").read()
    json_len = struct.unpack_from("<I", data, 12)[0]
    gltf = json.loads(data[20:20 + json_len])
    bin_at = 20 + json_len
    bin_len = struct.unpack_from("<I", data, bin_at)[0]
    return gltf, bytearray(data[bin_at + 8:bin_at + 8 + bin_len])


def write_glb(path, gltf, binary):
    while len(binary) % 4:
        binary.append(0)
    gltf["buffers"] = [{"byteLength": len(binary)}]
    text = json.dumps(gltf, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    total = 12 + 8 + len(text) + 8 + len(binary)
    with open(path, "wb") as f:
        f.write(struct.pack("<4sII", b"glTF", 2, total))
        f.write(struct.pack("<I4s", len(text), b"JSON") + text)
        f.write(struct.pack("<I4s", len(binary), b"BIN\0") + bytes(binary))


COMPONENT = {5121: "B", 5123: "H", 5125: "I", 5126: "f"}
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def read_accessor(gltf, binary, index):
    acc = gltf["accessors"][index]
    view = gltf["bufferViews"][acc["bufferView"]]
    fmt = COMPONENT[acc["componentType"]]
    n = WIDTH[acc["type"]]
    size = struct.calcsize(fmt)
    stride = view.get("byteStride", size * n)
    base = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    return [list(struct.unpack_from("<%d%s" % (n, fmt), binary, base + i * stride)) for i in range(acc["count"])]


def add_accessor(gltf, binary, rows, fmt, component_type, type_name, target=None):
    while len(binary) % 4:
        binary.append(0)
    offset = len(binary)
    for row in rows:
        binary.extend(struct.pack("<%d%s" % (len(row), fmt), *row))
    view = {"buffer": 0, "byteOffset": offset, "byteLength": len(binary) - offset}
    if target:
        view["target"] = target
    gltf["bufferViews"].append(view)
    gltf["accessors"].append({"bufferView": len(gltf["bufferViews"]) - 1, "componentType": component_type,
                              "count": len(rows), "type": type_name})
    return len(gltf["accessors"]) - 1


def split_skins(path):
    """Each skinned mesh gets its own skin: the upper body's bones (with the root) or the lower body's.
    Influences of bones outside a mesh's skin are dropped and the rest renormalized."""
    gltf, binary = read_glb(path)
    skin0 = gltf["skins"][0]
    ibm = read_accessor(gltf, binary, skin0["inverseBindMatrices"])
    names = [gltf["nodes"][n]["name"] for n in skin0["joints"]]
    mesh_nodes = [n for n in gltf["nodes"] if "mesh" in n and "skin" in n]
    assert len(mesh_nodes) == 2, mesh_nodes
    new_skins = []
    for node in mesh_nodes:
        keep = (UPPER | {"torso_joint_1"}) if node["name"] == "Upper" else LOWER
        order = [k for k, name in enumerate(names) if name in keep]
        remap = {old: new for new, old in enumerate(order)}
        for prim in gltf["meshes"][node["mesh"]]["primitives"]:
            joints = read_accessor(gltf, binary, prim["attributes"]["JOINTS_0"])
            weights = read_accessor(gltf, binary, prim["attributes"]["WEIGHTS_0"])
            new_joints, new_weights = [], []
            for j, w in zip(joints, weights):
                pairs = [(remap[j[k]], w[k]) for k in range(4) if w[k] > 0 and j[k] in remap] or [(0, 1.0)]
                total = sum(x for _, x in pairs)
                pairs += [(0, 0.0)] * (4 - len(pairs))
                new_joints.append([a for a, _ in pairs])
                new_weights.append([x / total for _, x in pairs])
            prim["attributes"]["JOINTS_0"] = add_accessor(gltf, binary, new_joints, "H", 5123, "VEC4", 34962)
            prim["attributes"]["WEIGHTS_0"] = add_accessor(gltf, binary, new_weights, "f", 5126, "VEC4", 34962)
        skin = {"name": node["name"], "joints": [skin0["joints"][k] for k in order],
                "inverseBindMatrices": add_accessor(gltf, binary, [ibm[k] for k in order], "f", 5126, "MAT4")}
        new_skins.append(skin)
        node["skin"] = len(new_skins) - 1
    gltf["skins"] = new_skins
    write_glb(path, gltf, binary)


def quat_of(node):
    r = node.get("rotation", [0, 0, 0, 1])
    return Quaternion((r[3], r[0], r[1], r[2]))


def node_matrix(node):
    t = Vector(node.get("translation", [0, 0, 0]))
    s = node.get("scale", [1, 1, 1])
    return Matrix.Translation(t) @ quat_of(node).to_matrix().to_4x4() @ Matrix.Diagonal((*s, 1.0))


def set_trs(node, m):
    t, r, s = m.decompose()
    node["translation"] = list(t)
    node["rotation"] = [r.x, r.y, r.z, r.w]
    node["scale"] = list(s)


def insert_nodes(path):
    """A non-joint socket node above each upper arm and each shin; the child keeps its world transform."""
    gltf, binary = read_glb(path)
    nodes = gltf["nodes"]
    by_name = {n["name"]: i for i, n in enumerate(nodes)}
    for k, name in enumerate(["arm_joint_L_1", "arm_joint_R_1", "leg_joint_L_2", "leg_joint_R_2"]):
        child = by_name[name]
        parent = next(i for i, n in enumerate(nodes) if child in n.get("children", []))
        local = node_matrix(nodes[child])
        socket = (Matrix.Translation(local.translation * 0.5) @
                  Quaternion((0.3, 0.5, -0.2), 0.4 + 0.2 * k).to_matrix().to_4x4() @ Matrix.Scale(0.5, 4))
        set_trs(nodes[child], socket.inverted() @ local)
        nodes.append({"name": name + "_socket", "children": [child]})
        set_trs(nodes[-1], socket)
        kids = nodes[parent]["children"]
        kids[kids.index(child)] = len(nodes) - 1
    write_glb(path, gltf, binary)


def drop_leaf_channels(path, names):
    gltf, binary = read_glb(path)
    drop = {i for i, n in enumerate(gltf["nodes"]) if n.get("name") in names}
    assert len(drop) == len(names), names
    for anim in gltf["animations"]:
        anim["channels"] = [c for c in anim["channels"] if c["target"].get("node") not in drop]
        used = sorted({c["sampler"] for c in anim["channels"]})
        remap = {old: new for new, old in enumerate(used)}
        anim["samplers"] = [anim["samplers"][i] for i in used]
        for c in anim["channels"]:
            c["sampler"] = remap[c["sampler"]]
    write_glb(path, gltf, binary)


scaled_armature(os.path.join(out_dir, "scaled_armature.glb"))
two_meshes(os.path.join(out_dir, "two_skins.glb"))
split_skins(os.path.join(out_dir, "two_skins.glb"))
arm, _ = load()
drop_animation(arm)
export(os.path.join(out_dir, "extra_nodes.glb"), animations=False)
insert_nodes(os.path.join(out_dir, "extra_nodes.glb"))
leaf_bones(os.path.join(out_dir, "leaf_joints.glb"))
drop_leaf_channels(os.path.join(out_dir, "leaf_joints.glb"), ["toe_L", "arm_joint_L_3"])
print("made", sorted(os.listdir(out_dir)))
