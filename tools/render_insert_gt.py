# Object-insertion ground truth (issue 26; retex insert, Wang et al. 2016 §7.1): ../shared/tools/render_gt.py extended to
# render the same scene twice, without and with an inserted box standing on the object (same lights, camera, sampling
# seed). The box's bottom centre is the point where the ray of photo pixel --at X,Y (pixel centre, retex convention)
# meets the mesh (Blender's ray cast), its lowest face on that point, turned --rotate DEG about +z, half extents
# --box HX,HY,HZ, a plain diffuse colour --box-color R,G,B (linear base colour). Writes OUT/photo.png (without),
# OUT/photo_with.png (with), OUT/camera.json, OUT/scene.json (lights, ambient, box). Added options:
#   --at X,Y (or w:X,Y,Z: the pixel a world point projects to) --box HX,HY,HZ --rotate DEG --box-color R,G,B
#   --lights "X,Y,Z:W;..." (point lights, offsets from the bounding-box centre, watts; default render_gt.py's two)
#   --world S (the uniform world's strength, default 0.15)
# Original header of render_gt.py follows.
# Blender (3.4, Debian) script: renders a ground-truth "product photo" of a part-segmented OBJ whose parts carry known
# textures by box projection in object space (so texture up = world +z on vertical faces, known texels per unit),
# lit by known point lights, from a known camera. Writes OUT/photo.png (RGBA, alpha = object), OUT/camera.json
# (retex/OpenCV convention), OUT/scene.json (lights, textures, scales), OUT/shading.png and OUT/shading.exr (white-albedo render, same lights; the EXR is linear and unclipped).
# usage: blender -b -P render_gt.py -- MESH.obj OUT PART=TEX[:TEXELS_PER_UNIT] ... [--az DEG --el DEG --dist D --size N --samples S]
import bpy, sys, json, math, os
from mathutils import Vector, Matrix
argv = sys.argv[sys.argv.index("--") + 1:]
mesh_path, out = argv[0], argv[1]; os.makedirs(out, exist_ok=True)
opts = {"--az": 35.0, "--el": 22.0, "--dist": 2.6, "--size": 640, "--samples": 48, "--rotate": 0.0, "--world": 0.15}
vecs = {"--at": None, "--box": None, "--box-color": "0.6,0.15,0.1", "--lights": "2.0,-2.5,3.0:700;-2.5,-1.0,1.5:180"}
tex = {}; i = 2
while i < len(argv):
    a = argv[i]
    if a in opts: opts[a] = float(argv[i + 1]); i += 2; continue
    if a in vecs: vecs[a] = argv[i + 1]; i += 2; continue
    part, spec = a.split("=", 1); path, _, tpu = spec.partition(":"); tex[part] = (path, float(tpu or 600)); i += 1
bpy.ops.wm.read_factory_settings(use_empty=True)
V = []; groups = {}; cur = "default"
for line in open(mesh_path):
    s_ = line.split()
    if not s_: continue
    if s_[0] == 'v': V.append(tuple(map(float, s_[1:4])))
    elif s_[0] in ('g', 'o'): cur = s_[1] if len(s_) > 1 else "default"
    elif s_[0] == 'f': groups.setdefault(cur, []).append([int(t.split('/')[0]) - 1 for t in s_[1:]])
objs = []
for gname, faces in groups.items():
    me = bpy.data.meshes.new(gname); me.from_pydata(V, [], faces); me.validate(); me.update()
    ob = bpy.data.objects.new(gname, me); bpy.context.scene.collection.objects.link(ob); objs.append(ob)
lo = Vector((1e9,) * 3); hi = Vector((-1e9,) * 3)
for o in objs:
    for v in o.data.vertices:
        w = o.matrix_world @ v.co; lo = Vector(map(min, lo, w)); hi = Vector(map(max, hi, w))
centre = (lo + hi) / 2
used = {}
for o in objs:
    name = o.name.split(".")[0]
    path, tpu = tex.get(name, (None, 600))
    mat = bpy.data.materials.new(name + "_gt"); mat.use_nodes = True
    nt = mat.node_tree; bsdf = nt.nodes["Principled BSDF"]; bsdf.inputs["Roughness"].default_value = 0.8
    bsdf.inputs["Specular"].default_value = 0.1
    if path:
        img = bpy.data.images.load(path); img.colorspace_settings.name = "sRGB"
        texn = nt.nodes.new("ShaderNodeTexImage"); texn.image = img; texn.projection = 'BOX'; texn.projection_blend = 0.15
        coord = nt.nodes.new("ShaderNodeTexCoord"); mapn = nt.nodes.new("ShaderNodeMapping")
        s = tpu / img.size[0]  # repeats per unit
        mapn.inputs["Scale"].default_value = (s, s, s)
        nt.links.new(coord.outputs["Object"], mapn.inputs["Vector"]); nt.links.new(mapn.outputs["Vector"], texn.inputs["Vector"])
        nt.links.new(texn.outputs["Color"], bsdf.inputs["Base Color"])
        used[name] = {"texture": os.path.basename(path), "texels_per_unit": tpu, "texture_size": list(img.size)}
    else:
        bsdf.inputs["Base Color"].default_value = (0.5, 0.5, 0.5, 1); used[name] = {"texture": None}
    o.data.materials.clear(); o.data.materials.append(mat)
scene = bpy.context.scene; scene.render.engine = 'CYCLES'; scene.cycles.device = 'CPU'; scene.cycles.samples = int(opts["--samples"])
scene.cycles.use_denoising = False
N = int(opts["--size"]); scene.render.resolution_x = scene.render.resolution_y = N; scene.render.resolution_percentage = 100
scene.render.film_transparent = True; scene.render.image_settings.file_format = 'PNG'; scene.render.image_settings.color_mode = 'RGBA'
scene.view_settings.view_transform = 'Standard'
world = bpy.data.worlds.new("w"); scene.world = world; world.use_nodes = True
world.node_tree.nodes["Background"].inputs["Strength"].default_value = opts["--world"]
lights = [(tuple(map(float, l.split(":")[0].split(","))), float(l.split(":")[1])) for l in vecs["--lights"].split(";")]
for k, (p, e) in enumerate(lights):
    ld = bpy.data.lights.new(f"L{k}", 'POINT'); ld.energy = e; ld.shadow_soft_size = 0.05
    lo_ = bpy.data.objects.new(f"L{k}", ld); lo_.location = Vector(p) + centre; scene.collection.objects.link(lo_)
az, el, d = math.radians(opts["--az"]), math.radians(opts["--el"]), opts["--dist"]
cam_d = bpy.data.cameras.new("cam"); cam_d.lens = 50; cam_d.sensor_width = 36; cam_d.sensor_fit = 'HORIZONTAL'
cam = bpy.data.objects.new("cam", cam_d); scene.collection.objects.link(cam); scene.camera = cam
cam.location = centre + Vector((d * math.cos(el) * math.sin(az), -d * math.cos(el) * math.cos(az), d * math.sin(el)))
direction = centre - cam.location; cam.rotation_euler = direction.to_track_quat('-Z', 'Y').to_euler()
bpy.context.view_layer.update()
scene.cycles.seed = 1  # the same sampling in both renders
# camera in the OpenCV convention
Rbw = cam.matrix_world.to_3x3().transposed()  # world -> blender camera
flip = Matrix(((1, 0, 0), (0, -1, 0), (0, 0, -1))); R = flip @ Rbw; t = -(R @ cam.location)
f = cam_d.lens / cam_d.sensor_width * N
json.dump({"width": N, "height": N, "K": [[f, 0, N / 2], [0, f, N / 2], [0, 0, 1]], "R": [list(r) for r in R], "t": list(t)},
          open(os.path.join(out, "camera.json"), "w"), indent=1)
scene.render.filepath = os.path.join(out, "photo.png"); bpy.ops.render.render(write_still=True)
# the box: bottom centre on the ray of pixel --at
if vecs["--at"].startswith("w:"):  # a world point: the pixel it projects to
    pw = Vector(tuple(map(float, vecs["--at"][2:].split(",")))); pc = R @ pw + t
    ax, ay = f * pc.x / pc.z + N / 2, f * pc.y / pc.z + N / 2
else:
    ax, ay = map(float, vecs["--at"].split(","))
hx, hy, hz = map(float, vecs["--box"].split(","))
col = list(map(float, vecs["--box-color"].split(",")))
xi, yi = math.floor(ax) + 0.5, math.floor(ay) + 0.5
d_cam = Vector(((xi - N / 2) / f, (yi - N / 2) / f, 1.0))
d_world = (R.transposed() @ d_cam).normalized()
dg = bpy.context.evaluated_depsgraph_get()
ok, hit, nrm, idx, hob, _ = scene.ray_cast(dg, cam.location, d_world)
assert ok, "the ray of --at misses the mesh"
th = math.radians(opts["--rotate"]); c_, s_ = math.cos(th), math.sin(th)
BV = []
for k in range(8):
    x = hx if k & 1 else -hx; y = hy if k & 2 else -hy; z = 2 * hz if k & 4 else 0.0
    BV.append((hit.x + c_ * x - s_ * y, hit.y + s_ * x + c_ * y, hit.z + z))
BF = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
me = bpy.data.meshes.new("box"); me.from_pydata(BV, [], BF); me.validate(); me.update()
box = bpy.data.objects.new("box", me); scene.collection.objects.link(box)
bm = bpy.data.materials.new("box_gt"); bm.use_nodes = True; bb = bm.node_tree.nodes["Principled BSDF"]
bb.inputs["Base Color"].default_value = (col[0], col[1], col[2], 1); bb.inputs["Roughness"].default_value = 0.8
bb.inputs["Specular"].default_value = 0.1
me.materials.append(bm)
bpy.context.view_layer.update()
scene.render.filepath = os.path.join(out, "photo_with.png"); bpy.ops.render.render(write_still=True)
json.dump({"mesh": os.path.basename(mesh_path), "parts": used, "lights": [{"position": list(Vector(p) + centre), "watts": e} for p, e in lights],
           "ambient": opts["--world"], "texture_up_world": [0, 0, 1], "projection": "box, object space",
           "box": {"at": [ax, ay], "hit": list(hit), "half_extents": [hx, hy, hz], "rotate_degrees": opts["--rotate"],
                   "base_color_linear": col, "roughness": 0.8, "specular": 0.1},
           "samples": int(opts["--samples"]), "seed": 1}, open(os.path.join(out, "scene.json"), "w"), indent=1)
