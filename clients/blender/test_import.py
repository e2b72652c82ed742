"""CI test of the toonwater add-on, run inside Blender in background mode.

Usage: blender -b --factory-startup --python clients/blender/test_import.py -- \
           JOB.tar SERVER_URL SESSION LIVE.glb PLAIN_DIR OUT_DIR
       blender -b --factory-startup JOB.blend --python clients/blender/test_import.py -- \
           --saved JOB.tar

First it installs the add-on file as a user would (Preferences > Add-ons > Install, then
enable; BLENDER_USER_SCRIPTS should point at a scratch folder) and checks that enabling adds
the operators and the File > Import entries and disabling removes them. JOB.tar: a job's
archive (drop preset, .glb with speeds), imported through the File > Import operator with
SERVER_URL to resolve the preset's frame_dt. SESSION: a paused session on that server,
fetched live and compared with LIVE.glb, its mesh.glb saved by curl. PLAIN_DIR: .glb files
written by `toonwater mesh --no-speed`, one frame apart, imported through the Python API
with frame_dt 0.01 s. Asserts one animated object per sequence, each scene frame's vertex
and face counts equal to its file's accessor counts, the palette material, the colour and
speed attributes, the scene's frame rate; renders one frame to OUT_DIR/frame.png (EEVEE;
headless, Blender falls back to Mesa's surfaceless EGL) and checks that it shows blue
water. The --saved form checks a .blend written by the add-on's command line, without the
add-on: one animated object, the counts per frame. Prints "blender add-on ok" at the end;
exits non-zero on the first failure.

Debian 12's Blender 3.4 runs its glTF importer on Debian's numpy 1.24, which removed
numpy.bool; the importer's np.empty(..., dtype=np.bool) then raises AttributeError. The
add-on aliases numpy.bool = bool before it calls the importer
(toonwater_import._allow_numpy_bool); this test goes through the add-on, so it runs with
that workaround, and says so on its first line.
"""

import math
import os
import shutil
import sys
import traceback

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import toonwater_import as tw  # noqa: E402

# render::Style::default().palette.water[1], the colour the .glb's material is made from.
PALETTE_WATER_SRGB = (38, 136, 212)


def linear(c):
    s = c / 255.0
    return s / 12.92 if s <= 0.04045 else ((s + 0.055) / 1.055) ** 2.4


WATER = [linear(c) for c in PALETTE_WATER_SRGB]


def check(cond, what):
    if not cond:
        raise AssertionError(what)
    print(f"ok   {what}")


def close(a, b, tol):
    return all(abs(x - y) <= tol for x, y in zip(a, b))


def sequence_files(obj, folder_or_archive):
    _, frames, _, scratch = tw.find_sequence(folder_or_archive)
    counts = [tw.glb_counts(f) for _, f in frames]
    if scratch:
        shutil.rmtree(scratch, ignore_errors=True)
    names = [os.path.basename(f) for _, f in frames]
    check(list(obj["toonwater_files"]) == names, f"{obj.name} lists the files {names}")
    return counts


def evaluated_counts(obj, scene, frame):
    """((vertices, faces, attribute names), colour per vertex or None, speed per vertex or
    None) of the object's evaluated mesh at `frame`."""
    import numpy as np

    scene.frame_set(frame)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    ev = obj.evaluated_get(depsgraph)
    mesh = ev.to_mesh()
    attrs = {a.name: a for a in mesh.attributes}
    info = (len(mesh.vertices), len(mesh.polygons), sorted(attrs))
    colours = speeds = None
    if tw.COLOUR_ATTRIBUTE in attrs:
        # The importer's colour attribute lives on face corners: take each vertex's from
        # a corner that uses it.
        corner = np.empty(4 * len(mesh.loops), dtype=np.float32)
        attrs[tw.COLOUR_ATTRIBUTE].data.foreach_get("color", corner)
        vertex_of = np.empty(len(mesh.loops), dtype=np.int64)
        mesh.loops.foreach_get("vertex_index", vertex_of)
        colours = np.zeros((len(mesh.vertices), 4), dtype=np.float32)
        colours[vertex_of] = corner.reshape(-1, 4)
    if tw.SPEED_ATTRIBUTE in attrs:
        speeds = np.empty(len(mesh.vertices), dtype=np.float32)
        attrs[tw.SPEED_ATTRIBUTE].data.foreach_get("value", speeds)
    ev.to_mesh_clear()
    return info, colours, speeds


def file_speeds(folder_or_archive, k):
    """The _SPEED values of the k-th file of a sequence, read straight from the file."""
    import numpy as np

    _, frames, _, scratch = tw.find_sequence(folder_or_archive)
    doc, blob = tw.read_glb(frames[k][1])
    if scratch:
        shutil.rmtree(scratch, ignore_errors=True)
    acc = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["_SPEED"]]
    view = doc["bufferViews"][acc["bufferView"]]
    return list(np.frombuffer(blob, "<f4", acc["count"], view.get("byteOffset", 0)))


def one_animated_object(scene, obj, others=()):
    """`obj` is the one visible object, besides those named in `others` (a start-up
    scene's), and a Geometry Nodes modifier animates it."""
    visible = [o for o in bpy.context.view_layer.objects if o.visible_get() and o.name not in others]
    check(visible == [obj], f"one visible object ({[o.name for o in visible]})")
    check(obj.type == "MESH", "it is a mesh object")
    mods = [m for m in obj.modifiers if m.type == "NODES"]
    check(len(mods) == 1 and mods[0].node_group is not None, "animated by one Geometry Nodes modifier")


def fps(scene):
    return scene.render.fps / scene.render.fps_base


def test_job_archive(archive, server, out_dir):
    print(f"--- job archive {archive}")
    scene = bpy.context.scene
    result = bpy.ops.import_scene.toonwater_sequence(filepath=archive, server=server)
    check(result == {"FINISHED"}, "File > Import > toonwater sequence finished")
    obj = bpy.context.view_layer.objects.active
    one_animated_object(scene, obj)
    counts = sequence_files(obj, archive)
    check(len(counts) >= 2, f"{len(counts)} meshes in the archive")
    check(obj["toonwater_frame_dt_source"] == "preset drop", "frame_dt from the job's preset")
    step = obj["toonwater_frame_step"]
    want_fps = 1.0 / (obj["toonwater_frame_dt"] * step)
    check(abs(fps(scene) - want_fps) < 1e-6 and abs(want_fps - 10.0) < 1e-6, f"scene fps {fps(scene)} = 1/(0.01 s x {step})")
    check((scene.frame_start, scene.frame_end) == (1, len(counts)), "scene frame range covers the files")
    for k, (verts, tris) in enumerate(counts):
        (v, f, names), colours, speeds = evaluated_counts(obj, scene, scene.frame_start + k)
        check((v, f) == (verts, tris), f"frame {scene.frame_start + k}: {v} vertices, {f} faces as in the file")
        check(tw.COLOUR_ATTRIBUTE in names and tw.SPEED_ATTRIBUTE in names, f"colour and speed attributes ({names})")
    check(sorted(speeds) == sorted(file_speeds(archive, -1)), "the speed attribute holds the file's _SPEED values")
    # Vertices below the ramp's start carry the palette water colour; the fastest are whiter.
    slow = colours[speeds < 0.5]
    check(len(slow) > 0, f"{len(slow)} slow vertices")
    check(close(slow[0][:3], WATER, 0.01), f"a slow vertex's colour {tuple(slow[0][:3])} is the palette water {WATER}")
    fastest = colours[speeds.argmax()]
    check(fastest[0] >= slow[0][0], f"the fastest vertex ({speeds.max():.2f} m/s) is no darker")
    check(float(speeds.min()) >= 0.0, f"speeds {speeds.min():.3f}..{speeds.max():.3f} m/s")
    materials = [m for m in bpy.data.materials if m.users > 0]
    check(len(materials) == 1, f"one material for the whole sequence ({[m.name for m in materials]})")
    mat = materials[0]
    check(mat.name == "toonwater water", "named after the file's material")
    check(close(mat.diffuse_color[:3], WATER, 1e-4), f"viewport colour {tuple(mat.diffuse_color)[:3]} is the palette water")
    bsdf = next(n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    base = bsdf.inputs["Base Color"]
    check(base.is_linked, "base colour comes from the colour attribute")
    check(abs(bsdf.inputs["Metallic"].default_value) < 1e-6, "metallic 0")
    check(0.2 <= bsdf.inputs["Roughness"].default_value <= 0.7, "moderate roughness")
    # The second file is the drop's impact: foam-white splash on a blue pool.
    render_frame(scene, obj, scene.frame_start + 1, os.path.join(out_dir, "frame.png"))
    return obj


def test_frame_dt_sources():
    print("--- frame_dt sources")
    over = {"spec": {"preset": "drop", "overrides": {"solver": {"frame_dt": 0.02}}}}
    check(tw.job_frame_dt(over) == (0.02, "job overrides"), "a job's overrides come first")
    scene = {"spec": {"scene": {"solver": {"frame_dt": 0.005}}}}
    check(tw.job_frame_dt(scene) == (0.005, "job scene"), "then its scene")
    bare = {"spec": {"scene": {"fluid": {}}}}
    check(tw.job_frame_dt(bare) == (0.01, "the scene default"), "a scene without one: 0.01 s")
    scene = bpy.context.scene
    for rate in (100.0, 30.0, 1.0 / 0.03):
        tw.set_scene_rate(scene, rate)
        check(abs(fps(scene) - rate) < 1e-4, f"{rate:.4g} fps as fps {scene.render.fps} / base {scene.render.fps_base:.4f}")


def test_plain_folder(folder):
    print(f"--- plain folder {folder}")
    clear()
    scene = bpy.context.scene
    obj = tw.import_sequence(folder, frame_dt=0.01)
    one_animated_object(scene, obj)
    counts = sequence_files(obj, folder)
    check(obj["toonwater_frame_dt_source"] == "given", "frame_dt as given")
    check(abs(fps(scene) - 100.0) < 1e-6, f"scene fps {fps(scene)} = 1/0.01 s")
    for k, (verts, tris) in enumerate(counts):
        (v, f, names), _, _ = evaluated_counts(obj, scene, scene.frame_start + k)
        check((v, f) == (verts, tris), f"frame {scene.frame_start + k}: {v} vertices, {f} faces as in the file")
        check(tw.COLOUR_ATTRIBUTE not in names and tw.SPEED_ATTRIBUTE not in names, "no speed, no colour attribute")
    mat = obj.data.materials[0]
    bsdf = next(n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    base = bsdf.inputs["Base Color"]
    check(not base.is_linked, "base colour is the material's own")
    check(close(base.default_value[:3], WATER, 1e-4), f"base colour {tuple(base.default_value)[:3]} is the palette water")


def test_live_session(server, session, saved):
    print(f"--- live session {session}")
    clear()
    scene = bpy.context.scene
    obj, frame = tw.fetch_live(server, session)
    check(obj.name == "toonwater live" and frame == 0, f"fetched frame {frame} of {session}")
    verts, tris = tw.glb_counts(saved)
    check((len(obj.data.vertices), len(obj.data.polygons)) == (verts, tris), f"{verts} vertices, {tris} faces as in mesh.glb")
    check(abs(fps(scene) - 100.0) < 1e-6, f"scene fps {fps(scene)} from the session's frame_dt")
    again, _ = tw.fetch_live(server, "")
    check(again == obj and len(bpy.data.meshes) == 1, "fetching again (newest session) replaces the mesh")
    check(len([m for m in bpy.data.materials if m.users]) == 1, "and keeps one material")
    # Background Blender runs no timers, so the refresh is checked as far as registering it.
    result = bpy.ops.import_scene.toonwater_live(server=server, session=session, refresh=0.5)
    check(result == {"FINISHED"} and len(bpy.data.meshes) == 1, "File > Import > toonwater live session finished")
    check(bpy.app.timers.is_registered(tw._live_tick), "a refresh period keeps the mesh refreshing")
    tw.unregister()
    check(not bpy.app.timers.is_registered(tw._live_tick), "unregistering stops the refresh")
    tw.register()


def clear():
    """Removes what an earlier import made, so the next one starts from an empty scene."""
    for collection in (bpy.data.objects, bpy.data.meshes, bpy.data.materials, bpy.data.node_groups):
        for item in list(collection):
            collection.remove(item)
    for child in list(bpy.context.scene.collection.children):
        bpy.data.collections.remove(child)


def render_frame(scene, obj, frame, path):
    """EEVEE, a sun and a camera looking down at the water; asserts a blue picture."""
    import mathutils

    scene.frame_set(frame)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    ev = obj.evaluated_get(depsgraph)
    corners = [ev.matrix_world @ mathutils.Vector(c) for c in ev.bound_box]
    centre = sum(corners, mathutils.Vector()) / 8
    size = max((c - centre).length for c in corners)
    cam = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    scene.collection.objects.link(cam)
    scene.camera = cam
    cam.location = centre + mathutils.Vector((0.5 * size, -2.9 * size, 2.1 * size))
    cam.rotation_euler = (centre - cam.location).to_track_quat("-Z", "Y").to_euler()
    sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
    scene.collection.objects.link(sun)
    sun.rotation_euler = (math.radians(35), math.radians(10), math.radians(25))
    sun.data.energy = 2.5
    world = bpy.data.worlds.new("sky")
    world.color = (0.6, 0.75, 0.9)
    scene.world = world
    scene.render.engine = "BLENDER_EEVEE"
    scene.view_settings.view_transform = "Standard"
    scene.render.resolution_x, scene.render.resolution_y = 640, 360
    scene.render.resolution_percentage = 100
    scene.eevee.taa_render_samples = 16
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    check(os.path.getsize(path) > 0, f"rendered {path}")
    image = bpy.data.images.load(path)
    px = list(image.pixels)
    n = len(px) // 4
    blue = sum(1 for i in range(n) if px[4 * i + 2] > px[4 * i] + 0.2 and px[4 * i + 2] > px[4 * i + 1] + 0.05)
    check(blue > 0.15 * n, f"{100.0 * blue / n:.0f} % of the picture is blue water")


def test_saved_blend(archive):
    """Run on a .blend saved by the add-on's command line, with the add-on not registered:
    the animation is the file's own."""
    print(f"--- saved .blend {bpy.data.filepath}")
    check(not hasattr(bpy.types, "IMPORT_SCENE_OT_toonwater_sequence"), "the add-on is not registered")
    scene = bpy.context.scene
    obj = bpy.data.objects["toonwater water"]
    # The command line imported into Blender's start-up scene.
    one_animated_object(scene, obj, others=("Cube", "Light", "Camera"))
    counts = sequence_files(obj, archive)
    check(abs(fps(scene) - 10.0) < 1e-6, f"scene fps {fps(scene)} saved")
    for k, (verts, tris) in enumerate(counts):
        (v, f, _), _, _ = evaluated_counts(obj, scene, scene.frame_start + k)
        check((v, f) == (verts, tris), f"frame {scene.frame_start + k}: {v} vertices, {f} faces as in the file")


def report_numpy():
    import numpy as np

    missing = "bool" not in vars(np)
    tw._allow_numpy_bool()
    note = "removed there, aliased to bool by the add-on" if missing else "present"
    print(f"--- numpy {np.__version__}: numpy.bool {note} (Blender 3.4's glTF importer uses it)")


def test_install():
    """Installs and enables the add-on file as Preferences > Add-ons does, then disables it."""
    import addon_utils

    print("--- install")
    result = bpy.ops.preferences.addon_install(filepath=os.path.join(HERE, "toonwater_import.py"), overwrite=True)
    check(result == {"FINISHED"}, "Preferences > Add-ons > Install finished")
    info = next((addon_utils.module_bl_info(m) for m in addon_utils.modules() if m.__name__ == "toonwater_import"), None)
    check(info is not None and info["category"] == "Import-Export", f"listed as an add-on ({info and info['name']})")

    def menu_labels():
        menu = bpy.types.TOPBAR_MT_file_import
        return [getattr(f, "__name__", "") for f in getattr(menu.draw, "_draw_funcs", [])]

    bpy.ops.preferences.addon_enable(module="toonwater_import")
    check(hasattr(bpy.types, "IMPORT_SCENE_OT_toonwater_sequence"), "enabling registers the sequence operator")
    check(hasattr(bpy.types, "IMPORT_SCENE_OT_toonwater_live"), "and the live-session operator")
    check("_menu" in menu_labels(), "and adds them to File > Import")
    bpy.ops.preferences.addon_disable(module="toonwater_import")
    check(not hasattr(bpy.types, "IMPORT_SCENE_OT_toonwater_sequence"), "disabling unregisters them")
    check("_menu" not in menu_labels(), "and removes the File > Import entries")


def main():
    args = sys.argv[sys.argv.index("--") + 1 :]
    report_numpy()
    if args[0] == "--saved":
        test_saved_blend(args[1])
        print("blender add-on ok")
        return
    archive, server, session, live, plain, out_dir = args
    bpy.ops.wm.read_factory_settings(use_empty=True)
    test_install()
    tw.register()
    test_job_archive(archive, server, out_dir)
    test_live_session(server, session, live)
    test_plain_folder(plain)
    test_frame_dt_sources()
    print("blender add-on ok")


if __name__ == "__main__":
    try:
        main()
    except Exception:
        traceback.print_exc()
        sys.exit(1)
