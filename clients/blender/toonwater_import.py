"""toonwater for Blender: a job's .glb sequence as one animated object, and a live session's mesh.

Install: Edit > Preferences > Add-ons > Install..., pick this file, tick "toonwater".
Then File > Import > "toonwater sequence" (a folder of frame_000042.glb / mesh_00042.glb
files, a job folder, a job's archive.tar or its job.json) and File > Import > "toonwater
live session" (a running server's session). From a script:

    import toonwater_import as tw
    tw.register()
    obj = tw.import_sequence("job.tar", server="http://127.0.0.1:8080")

The sequence becomes ONE object whose Geometry Nodes modifier shows, at each scene frame,
the mesh of that frame; the per-frame meshes live in an excluded collection. Geometry
Nodes is evaluated by Blender itself, so the animation plays in the viewport and renders
(F12, `blender -b file.blend -a`) from the saved .blend without this add-on; a
frame-change handler would only run where the add-on is installed and enabled. Each
frame's surface has its own vertex count and topology, which rules out shape keys.

Only the standard library, numpy and Blender's own glTF importer are used.
"""

import json
import math
import os
import re
import shutil
import struct
import subprocess
import tarfile
import tempfile
import urllib.error
import urllib.request

import bpy
import numpy as np
from bpy.props import BoolProperty, FloatProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

bl_info = {
    "name": "toonwater",
    "author": "toonwater",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "File > Import > toonwater sequence / toonwater live session",
    "description": "Import a toonwater job's .glb meshes as one animated object, or a live session's mesh",
    "category": "Import-Export",
}

# The scene schema's default solver.frame_dt (s): used when a job names a preset and
# neither a server nor the toonwater binary can say the preset's own.
DEFAULT_FRAME_DT = 0.01
# The last run of digits in a file name is its frame number: frame_000042.glb -> 42.
FRAME_NUMBER = re.compile(r"(\d+)(?!.*\d)")
# Name of the float point attribute that carries the file's _SPEED (m/s).
SPEED_ATTRIBUTE = "speed"
# Name Blender's glTF importer gives the colour attribute it reads from COLOR_0.
COLOUR_ATTRIBUTE = "Col"


class ToonwaterError(Exception):
    """An input this add-on cannot use; the message says which and why."""


# --- .glb files ---------------------------------------------------------------------


def read_glb(path):
    """(json dict, BIN chunk bytes or b"") of a glTF binary file."""
    with open(path, "rb") as f:
        data = f.read()
    if len(data) < 20:
        raise ToonwaterError(f"{path}: too short for a glTF binary")
    magic, version, length = struct.unpack_from("<4sII", data)
    if magic != b"glTF" or version != 2 or length != len(data):
        raise ToonwaterError(f"{path}: not a glTF 2 binary")
    json_len, json_type = struct.unpack_from("<I4s", data, 12)
    if json_type != b"JSON":
        raise ToonwaterError(f"{path}: first chunk is not JSON")
    doc = json.loads(data[20 : 20 + json_len])
    rest = 20 + json_len
    blob = b""
    if rest + 8 <= len(data):
        bin_len, bin_type = struct.unpack_from("<I4s", data, rest)
        if bin_type == b"BIN\x00":
            blob = data[rest + 8 : rest + 8 + bin_len]
    return doc, blob


def _accessor(doc, blob, index, dtype, width):
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    count = acc["count"] * width
    return np.frombuffer(blob, dtype=dtype, count=count, offset=start)


def glb_counts(path):
    """(vertices, triangles) of a toonwater .glb as its accessors state them; (0, 0) when
    the file holds no mesh."""
    doc, _ = read_glb(path)
    if not doc.get("meshes"):
        return 0, 0
    prim = doc["meshes"][0]["primitives"][0]
    vertices = doc["accessors"][prim["attributes"]["POSITION"]]["count"]
    triangles = doc["accessors"][prim["indices"]]["count"] // 3
    return vertices, triangles


def _speeds_in_blender_order(doc, blob):
    """The file's _SPEED per Blender vertex, or None. Blender's importer keeps the vertices
    the triangles use, in index order (numpy.unique of the indices)."""
    if not doc.get("meshes"):
        return None
    prim = doc["meshes"][0]["primitives"][0]
    if "_SPEED" not in prim["attributes"]:
        return None
    speeds = _accessor(doc, blob, prim["attributes"]["_SPEED"], "<f4", 1)
    n = doc["accessors"][prim["indices"]]["count"]
    indices = _accessor(doc, blob, prim["indices"], "<u4", 1)[:n]
    return speeds[np.unique(indices)]


def _allow_numpy_bool():
    """Blender 3.4's glTF importer uses numpy.bool, which numpy 1.24 removed (Debian 12
    ships 1.24 as the numpy Blender uses); it meant the builtin bool. The module dict is
    looked at, not hasattr, which makes numpy 1.24 warn."""
    if "bool" not in vars(np):
        np.bool = bool


def import_glb_mesh(path, name):
    """Imports one .glb with Blender's glTF importer and returns its mesh data (named
    `name`, with the float attribute `speed` from _SPEED when present), removing the
    objects the importer made. A file without a mesh gives an empty mesh."""
    _allow_numpy_bool()
    before = set(bpy.data.objects)
    result = bpy.ops.import_scene.gltf(filepath=path, merge_vertices=False)
    if "FINISHED" not in result:
        raise ToonwaterError(f"{path}: Blender's glTF importer failed")
    made = [o for o in bpy.data.objects if o not in before]
    meshes = [o.data for o in made if o.type == "MESH"]
    mesh = meshes[0] if meshes else bpy.data.meshes.new(name)
    for obj in made:
        bpy.data.objects.remove(obj)
    mesh.name = name
    doc, blob = read_glb(path)
    speeds = _speeds_in_blender_order(doc, blob)
    if speeds is not None and len(speeds) == len(mesh.vertices):
        attr = mesh.attributes.new(SPEED_ATTRIBUTE, "FLOAT", "POINT")
        attr.data.foreach_set("value", speeds.astype(np.float32))
    return mesh


def _share_material(meshes):
    """Gives every mesh the first mesh's material (the importer makes one per file), set
    up so it also works on the Geometry Nodes output and in solid/workbench views."""
    material = next((m.materials[0] for m in meshes if m.materials and m.materials[0]), None)
    if material is None:
        return None
    water = material.get("water_colour")
    if water is not None:
        material.diffuse_color = (*list(water), 1.0)
    if material.node_tree is not None:
        for node in material.node_tree.nodes:
            if node.type == "VERTEX_COLOR":
                # Empty means "the active colour attribute", which realized instances lose.
                node.layer_name = COLOUR_ATTRIBUTE
    for mesh in meshes:
        old = mesh.materials[0] if mesh.materials else None
        if old is material:
            continue
        if mesh.materials:
            mesh.materials[0] = material
        else:
            mesh.materials.append(material)
        if old is not None and old.users == 0:
            bpy.data.materials.remove(old)
    return material


# --- sequences and jobs -------------------------------------------------------------


def _safe_extract(archive, into):
    """Extracts the .glb files and the manifest of a job archive (plain files only)."""
    with tarfile.open(archive) as tar:
        for member in tar.getmembers():
            base = os.path.basename(member.name)
            if not member.isfile() or base != member.name:
                continue
            if not (base.endswith(".glb") or base in ("manifest.json", "job.json")):
                continue
            src = tar.extractfile(member)
            with open(os.path.join(into, base), "wb") as dst:
                shutil.copyfileobj(src, dst)


def find_sequence(path):
    """(folder, [(frame number, file path)], job record or None, temporary folder or None)
    for a folder, a .glb in it, a job.json or a job's archive.tar. Files are ordered by
    the last number in their names."""
    path = os.path.abspath(bpy.path.abspath(path))
    scratch = None
    if os.path.isfile(path) and path.endswith(".tar"):
        scratch = tempfile.mkdtemp(prefix="toonwater-")
        _safe_extract(path, scratch)
        folder = scratch
    elif os.path.isfile(path):
        folder = os.path.dirname(path)
    elif os.path.isdir(path):
        folder = path
    else:
        raise ToonwaterError(f"{path}: no such file or folder")
    frames = []
    for name in os.listdir(folder):
        if not name.endswith(".glb"):
            continue
        match = FRAME_NUMBER.search(name[: -len(".glb")])
        frames.append((int(match.group(1)) if match else None, os.path.join(folder, name)))
    if not frames:
        raise ToonwaterError(f"{path}: no .glb files")
    if any(n is None for n, _ in frames):
        frames = [(i, f) for i, (_, f) in enumerate(sorted(frames, key=lambda t: t[1]))]
    frames.sort()
    # An archive's manifest.json and a job folder's job.json both carry the job's spec.
    record = None
    for name in ("manifest.json", "job.json"):
        described = os.path.join(folder, name)
        if os.path.isfile(described):
            with open(described, encoding="utf-8") as f:
                record = json.load(f)
            break
    return folder, frames, record, scratch


def _http_json(url):
    with urllib.request.urlopen(url, timeout=30) as res:
        return json.loads(res.read())


def _preset_frame_dt(preset, server):
    """The preset's solver.frame_dt from the server or the toonwater binary, or None."""
    if server:
        try:
            scene = _http_json(f"{server.rstrip('/')}/v1/presets/{preset}")
            return scene.get("solver", {}).get("frame_dt", DEFAULT_FRAME_DT)
        except (urllib.error.URLError, ValueError, OSError):
            pass
    binary = os.environ.get("TOONWATER_BIN") or shutil.which("toonwater")
    if binary:
        try:
            out = subprocess.run([binary, "presets", preset], capture_output=True, check=True, timeout=30)
            return json.loads(out.stdout).get("solver", {}).get("frame_dt", DEFAULT_FRAME_DT)
        except (OSError, subprocess.SubprocessError, ValueError):
            pass
    return None


def job_frame_dt(record, server=None):
    """(solver.frame_dt in s, where it came from) for a job record: its overrides, its
    scene, its preset (asked of `server` or the toonwater binary), else the default."""
    spec = record.get("spec", {}) if record else {}
    for key in ("overrides", "scene"):
        dt = ((spec.get(key) or {}).get("solver") or {}).get("frame_dt")
        if dt:
            return float(dt), f"job {key}"
    preset = spec.get("preset")
    if preset:
        dt = _preset_frame_dt(preset, server)
        if dt:
            return float(dt), f"preset {preset}"
    if spec.get("scene") is not None:
        return DEFAULT_FRAME_DT, "the scene default"
    return DEFAULT_FRAME_DT, "the scene default (no job spec, or its preset could not be resolved)"


def set_scene_rate(scene, frames_per_second):
    """Sets the scene's frame rate (Blender stores fps / fps_base)."""
    fps = max(1, math.ceil(frames_per_second - 1e-6))
    scene.render.fps = fps
    scene.render.fps_base = fps / frames_per_second


def _sequence_nodes(name, collection, count, start_frame):
    """Geometry Nodes group showing child `floor(frame - start)` (clamped) of `collection`."""
    group = bpy.data.node_groups.new(name, "GeometryNodeTree")
    if hasattr(group, "interface"):
        # Blender 4.0 replaced a group's inputs/outputs lists with one interface.
        group.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
        start = group.interface.new_socket("Start Frame", in_out="INPUT", socket_type="NodeSocketInt")
        group.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    else:
        group.inputs.new("NodeSocketGeometry", "Geometry")
        start = group.inputs.new("NodeSocketInt", "Start Frame")
        group.outputs.new("NodeSocketGeometry", "Geometry")
    start.default_value = start_frame
    nodes, links = group.nodes, group.links
    inputs = nodes.new("NodeGroupInput")
    outputs = nodes.new("NodeGroupOutput")
    children = nodes.new("GeometryNodeCollectionInfo")
    children.transform_space = "ORIGINAL"
    children.inputs["Collection"].default_value = collection
    # Children come sorted by name, which is the frame order (zero-padded numbers).
    children.inputs["Separate Children"].default_value = True
    children.inputs["Reset Children"].default_value = True
    time = nodes.new("GeometryNodeInputSceneTime")
    offset = nodes.new("ShaderNodeMath")
    offset.operation = "SUBTRACT"
    links.new(time.outputs["Frame"], offset.inputs[0])
    links.new(inputs.outputs["Start Frame"], offset.inputs[1])
    whole = nodes.new("ShaderNodeMath")
    whole.operation = "FLOOR"
    links.new(offset.outputs[0], whole.inputs[0])
    clamp = nodes.new("ShaderNodeClamp")
    clamp.inputs["Min"].default_value = 0.0
    clamp.inputs["Max"].default_value = float(count - 1)
    links.new(whole.outputs[0], clamp.inputs["Value"])
    index = nodes.new("GeometryNodeInputIndex")
    other = nodes.new("FunctionNodeCompare")
    other.data_type = "FLOAT"
    other.operation = "NOT_EQUAL"
    other.inputs["Epsilon"].default_value = 0.5
    links.new(index.outputs[0], other.inputs["A"])
    links.new(clamp.outputs[0], other.inputs["B"])
    delete = nodes.new("GeometryNodeDeleteGeometry")
    delete.domain = "INSTANCE"
    links.new(children.outputs[0], delete.inputs["Geometry"])
    links.new(other.outputs[0], delete.inputs["Selection"])
    realize = nodes.new("GeometryNodeRealizeInstances")
    links.new(delete.outputs[0], realize.inputs[0])
    links.new(realize.outputs[0], outputs.inputs[0])
    for i, node in enumerate([inputs, time, offset, whole, clamp, index, other, children, delete, realize, outputs]):
        node.location = (200 * i, 0)
    return group


def import_sequence(
    path,
    frame_dt=None,
    server=None,
    start_frame=1,
    name="toonwater water",
    set_scene_fps=True,
    set_frame_range=True,
    context=None,
):
    """Imports a toonwater .glb sequence as one animated object and returns it.

    path: a folder of .glb files, one of them, a job folder or job.json, or a job's
    archive.tar. frame_dt: seconds per simulation frame (None: from job.json; see
    job_frame_dt). server: a toonwater server URL, to look up a job's preset. The files'
    frame numbers place them: file n is shown from scene frame
    start_frame + (n - first) / step, step being the files' common frame spacing, and the
    scene's rate is 1 / (frame_dt * step) frames per second."""
    context = context or bpy.context
    scene = context.scene
    folder, frames, record, scratch = find_sequence(path)
    try:
        source = "given"
        if not frame_dt:
            frame_dt, source = job_frame_dt(record, server)
        numbers = [n for n, _ in frames]
        step = 0
        for a, b in zip(numbers, numbers[1:]):
            step = math.gcd(step, b - a)
        step = step or 1
        obj_mesh = bpy.data.meshes.new(name)
        obj = bpy.data.objects.new(name, obj_mesh)
        prefix = obj.name
        holder = bpy.data.collections.new(f"{prefix} frames")
        context.collection.objects.link(obj)
        context.collection.children.link(holder)
        meshes = {}
        for n, file in frames:
            meshes[n] = import_glb_mesh(file, f"{prefix} {n:06d}")
        # One child per scene frame; a gap in the numbers repeats the mesh before it.
        slots = (numbers[-1] - numbers[0]) // step + 1
        current = meshes[numbers[0]]
        for k in range(slots):
            current = meshes.get(numbers[0] + k * step, current)
            child = bpy.data.objects.new(f"{prefix} {k:06d}", current)
            holder.objects.link(child)
        material = _share_material(list(meshes.values()))
        if material is not None:
            obj_mesh.materials.append(material)
        layer = context.view_layer.layer_collection
        for child in _walk(layer):
            if child.collection == holder:
                child.exclude = True
        group = _sequence_nodes(f"{prefix} sequence", holder, slots, start_frame)
        modifier = obj.modifiers.new("toonwater sequence", "NODES")
        modifier.node_group = group
        obj["toonwater_frame_dt"] = frame_dt
        obj["toonwater_frame_dt_source"] = source
        obj["toonwater_frame_step"] = step
        obj["toonwater_first_frame"] = numbers[0]
        obj["toonwater_files"] = [os.path.basename(f) for _, f in frames]
        if set_scene_fps:
            set_scene_rate(scene, 1.0 / (frame_dt * step))
        if set_frame_range:
            scene.frame_start = start_frame
            scene.frame_end = start_frame + slots - 1
        for other in context.view_layer.objects:
            other.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        return obj
    finally:
        if scratch:
            shutil.rmtree(scratch, ignore_errors=True)


def _walk(layer_collection):
    yield layer_collection
    for child in layer_collection.children:
        yield from _walk(child)


# --- live sessions ------------------------------------------------------------------


def fetch_live(server, session="", name="toonwater live", set_scene_fps=True, context=None, query=""):
    """Fetches a live session's current mesh (GET /v1/sessions/{id}/mesh.glb) into the
    object `name`, replacing its previous mesh, and returns (object, frame). An empty
    `session` takes the newest session on the server. `query` is passed on (e.g.
    "cell_size=0.005")."""
    context = context or bpy.context
    base = server.rstrip("/")
    if not session:
        sessions = _http_json(f"{base}/v1/sessions").get("sessions", [])
        if not sessions:
            raise ToonwaterError(f"{base} has no live session")
        session = sessions[-1]["id"]
    status = _http_json(f"{base}/v1/sessions/{session}")
    url = f"{base}/v1/sessions/{session}/mesh.glb" + (f"?{query}" if query else "")
    with urllib.request.urlopen(url, timeout=60) as res:
        data = res.read()
        frame = int(res.headers.get("x-frame", status.get("frame", 0)))
    fd, tmp = tempfile.mkstemp(suffix=".glb", prefix="toonwater-live-")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        mesh = import_glb_mesh(tmp, f"{name} {frame:06d}")
    finally:
        os.remove(tmp)
    obj = bpy.data.objects.get(name)
    if obj is None:
        obj = bpy.data.objects.new(name, mesh)
        context.collection.objects.link(obj)
    else:
        old = obj.data
        material = old.materials[0] if old.materials else None
        obj.data = mesh
        if material is not None and mesh.materials:
            spare = mesh.materials[0]
            mesh.materials[0] = material
            if spare is not material and spare.users == 0:
                bpy.data.materials.remove(spare)
        if old.users == 0:
            bpy.data.meshes.remove(old)
    _share_material([mesh])
    obj["toonwater_session"] = session
    obj["toonwater_frame"] = frame
    if set_scene_fps and status.get("frame_dt"):
        set_scene_rate(context.scene, 1.0 / status["frame_dt"])
    return obj, frame


_live = {}


def _live_tick():
    """bpy.app.timers callback: refresh the live object; stop on the first error."""
    try:
        fetch_live(_live["server"], _live["session"], _live["name"], set_scene_fps=False)
    except (ToonwaterError, OSError, ValueError) as e:
        print(f"toonwater live: stopped: {e}")
        _live.clear()
        return None
    return _live.get("every")


# --- operators and menus ------------------------------------------------------------


class IMPORT_SCENE_OT_toonwater_sequence(bpy.types.Operator, ImportHelper):
    """Import a toonwater job's .glb sequence as one animated object"""

    bl_idname = "import_scene.toonwater_sequence"
    bl_label = "Import toonwater sequence"
    bl_options = {"REGISTER", "UNDO"}

    filter_glob: StringProperty(default="*.glb;*.tar;*.json", options={"HIDDEN"})
    directory: StringProperty(subtype="DIR_PATH", options={"HIDDEN"})
    frame_dt: FloatProperty(
        name="Frame dt (s)",
        description="Seconds per simulation frame; 0 reads it from the job's job.json",
        default=0.0,
        min=0.0,
        precision=4,
    )
    server: StringProperty(
        name="Server",
        description="toonwater server URL, to look up the frame_dt of a job's preset (optional)",
        default="",
    )
    start_frame: IntProperty(name="Start frame", default=1)
    set_scene_fps: BoolProperty(name="Set scene frame rate", default=True)
    set_frame_range: BoolProperty(name="Set scene frame range", default=True)

    def execute(self, context):
        path = self.filepath or self.directory
        try:
            obj = import_sequence(
                path,
                frame_dt=self.frame_dt or None,
                server=self.server or None,
                start_frame=self.start_frame,
                set_scene_fps=self.set_scene_fps,
                set_frame_range=self.set_frame_range,
                context=context,
            )
        except (ToonwaterError, OSError, ValueError) as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        files = len(obj["toonwater_files"])
        self.report(
            {"INFO"},
            f"{obj.name}: {files} meshes, frame_dt {obj['toonwater_frame_dt']} s from {obj['toonwater_frame_dt_source']}",
        )
        return {"FINISHED"}


class IMPORT_SCENE_OT_toonwater_live(bpy.types.Operator):
    """Fetch a live toonwater session's current mesh (and optionally keep refreshing it)"""

    bl_idname = "import_scene.toonwater_live"
    bl_label = "Import toonwater live session"
    bl_options = {"REGISTER", "UNDO"}

    server: StringProperty(name="Server", default="http://127.0.0.1:8080")
    session: StringProperty(name="Session", description="Session id; empty takes the newest", default="")
    refresh: FloatProperty(
        name="Refresh every (s)",
        description="0 fetches once; more keeps fetching until an error or the next import",
        default=0.0,
        min=0.0,
    )

    def invoke(self, context, event):
        return context.window_manager.invoke_props_dialog(self)

    def execute(self, context):
        try:
            obj, frame = fetch_live(self.server, self.session, context=context)
        except (ToonwaterError, OSError, ValueError) as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        if bpy.app.timers.is_registered(_live_tick):
            bpy.app.timers.unregister(_live_tick)
        _live.clear()
        if self.refresh > 0:
            _live.update(server=self.server, session=obj["toonwater_session"], name=obj.name, every=self.refresh)
            bpy.app.timers.register(_live_tick, first_interval=self.refresh)
        self.report({"INFO"}, f"{obj.name}: session {obj['toonwater_session']} frame {frame}")
        return {"FINISHED"}


def _menu(self, context):
    self.layout.operator(IMPORT_SCENE_OT_toonwater_sequence.bl_idname, text="toonwater sequence (.glb folder, job)")
    self.layout.operator(IMPORT_SCENE_OT_toonwater_live.bl_idname, text="toonwater live session")


_classes = (IMPORT_SCENE_OT_toonwater_sequence, IMPORT_SCENE_OT_toonwater_live)


def register():
    for cls in _classes:
        bpy.utils.register_class(cls)
    bpy.types.TOPBAR_MT_file_import.append(_menu)


def unregister():
    if bpy.app.timers.is_registered(_live_tick):
        bpy.app.timers.unregister(_live_tick)
    bpy.types.TOPBAR_MT_file_import.remove(_menu)
    for cls in reversed(_classes):
        bpy.utils.unregister_class(cls)


def main(argv):
    """Command line: `blender -b --python toonwater_import.py -- PATH [options]` imports a
    sequence and saves a .blend; with no arguments it only registers the add-on (as
    "Run Script" in Blender's text editor does)."""
    import argparse

    register()
    if not argv:
        return
    p = argparse.ArgumentParser(prog="blender -b --python toonwater_import.py --")
    p.add_argument("path", help="folder of .glb files, job folder, job.json or job archive (.tar)")
    p.add_argument("--frame-dt", type=float, default=None, help="s per simulation frame (default: from job.json)")
    p.add_argument("--server", default=None, help="toonwater server URL, to resolve a job's preset")
    p.add_argument("--start-frame", type=int, default=1)
    p.add_argument("--save", required=True, help="the .blend file to write")
    a = p.parse_args(argv)
    obj = import_sequence(a.path, frame_dt=a.frame_dt, server=a.server, start_frame=a.start_frame)
    bpy.ops.wm.save_as_mainfile(filepath=os.path.abspath(a.save))
    scene = bpy.context.scene
    print(
        f"toonwater: {len(obj['toonwater_files'])} meshes as {obj.name!r}, frames "
        f"{scene.frame_start}-{scene.frame_end} at {scene.render.fps / scene.render.fps_base:g} fps "
        f"(frame_dt {obj['toonwater_frame_dt']} s from {obj['toonwater_frame_dt_source']}) -> {a.save}"
    )


if __name__ == "__main__":
    import sys

    main(sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else [])
