#!/usr/bin/env python3
"""Writes the malformed-input corpus of tests/data/bad/: each file is a small valid glTF/GLB with one
defect, and expected.json maps file -> a piece of text the loader's error must contain (the JSON
path or the problem). tests/unit/test_bad_inputs.cpp loads every file and checks that the load fails
with that text and the file's name, and never crashes (run it under the asan preset too).

Run from anywhere: python3 tests/data/bad/make_bad.py (deterministic; the files are committed)."""
import base64
import copy
import json
import math
import os
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))


def png_rgb(w, h):
    rows = []
    for y in range(h):
        row = bytearray(b"\0")  # filter type 0
        for x in range(w):
            row += bytes(((x * 40) % 256, (y * 60) % 256, 128))
        rows.append(bytes(row))
    raw = b"".join(rows)

    def chunk(t, d):
        c = struct.pack(">I", len(d)) + t + d
        return c + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def data_uri(mime, data):
    return "data:%s;base64,%s" % (mime, base64.b64encode(data).decode())


def base_bin(positions=None):
    """A quad: 4 vertices (POSITION, NORMAL, TEXCOORD_0) and 6 uint16 indices."""
    pos = positions or [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)]
    nrm = [(0, 0, 1)] * 4
    uv = [(0, 1), (1, 1), (1, 0), (0, 0)]
    b = b"".join(struct.pack("<3f", *p) for p in pos)
    b += b"".join(struct.pack("<3f", *n) for n in nrm)
    b += b"".join(struct.pack("<2f", *t) for t in uv)
    b += struct.pack("<6H", 0, 1, 2, 0, 2, 3) + b"\0\0"
    return b


def base_doc(bin_data):
    return {
        "asset": {"version": "2.0", "generator": "clpt tests/data/bad/make_bad.py"},
        "scene": 0,
        "scenes": [{"nodes": [0, 2]}],
        "nodes": [{"mesh": 0, "children": [1]}, {"camera": 0, "translation": [0, 0, 4]},
                  {"extensions": {"KHR_lights_punctual": {"light": 0}}, "rotation": [-0.5, 0, 0, 0.8660254]}],
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [{"type": "directional", "intensity": 3}]}},
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.01}}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2},
                                    "indices": 3, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "roughnessFactor": 0.5}}],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"magFilter": 9729, "minFilter": 9987}],
        "images": [{"uri": data_uri("image/png", png_rgb(4, 4))}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [-1, -1, 0], "max": [1, 1, 0]},
            {"bufferView": 0, "byteOffset": 48, "componentType": 5126, "count": 4, "type": "VEC3"},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"},
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 96},
            {"buffer": 0, "byteOffset": 96, "byteLength": 32},
            {"buffer": 0, "byteOffset": 128, "byteLength": 12},
        ],
        "buffers": [{"byteLength": len(bin_data), "uri": data_uri("application/octet-stream", bin_data)}],
    }


def glb(doc, bin_data):
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    bn = bin_data + b"\0" * (-len(bin_data) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(bn), 0x004E4942) + bn
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


def main():
    out = {}

    def write(name, data, expect):
        with open(os.path.join(HERE, name), "wb") as f:
            f.write(data if isinstance(data, bytes) else data.encode())
        out[name] = expect

    def gltf(name, mutate, expect, bin_data=None):
        b = bin_data if bin_data is not None else base_bin()
        d = base_doc(b)
        mutate(d)
        write(name, json.dumps(d, indent=1), expect)

    # The valid base itself is not in the corpus; the test loads it from the generator's output to
    # prove the mutations are what breaks the files.
    b = base_bin()
    with open(os.path.join(HERE, "valid.gltf.txt"), "w") as f:
        f.write(json.dumps(base_doc(b), indent=1))
    gd = base_doc(b)
    gd["buffers"][0].pop("uri")
    good_glb = glb(gd, b)
    with open(os.path.join(HERE, "valid.glb.bin"), "wb") as f:
        f.write(good_glb)

    # ---- Container: JSON and GLB framing ----
    write("empty.gltf", b"", "JSON")
    write("not_json.gltf", "{ \"asset\": { \"version\": \"2.0\" ", "JSON")
    write("json_array.gltf", "[1, 2, 3]", "JSON")
    write("no_asset.gltf", json.dumps({"scenes": []}), "asset")
    write("glb_truncated_header.glb", good_glb[:10], "GLB")
    write("glb_truncated_json.glb", good_glb[:40], "GLB")
    write("glb_truncated_bin.glb", good_glb[:len(good_glb) - 60], "GLB")
    bad_version = bytearray(good_glb)
    struct.pack_into("<I", bad_version, 4, 3)
    write("glb_version3.glb", bytes(bad_version), "GLB")
    huge_chunk = bytearray(good_glb)
    struct.pack_into("<I", huge_chunk, 12, 0x7FFFFFF0)
    write("glb_chunk_length_overflow.glb", bytes(huge_chunk), "GLB")

    # ---- Buffers and views ----
    gltf("buffer_uri_missing_file.gltf", lambda d: d["buffers"][0].update(uri="no_such_file.bin"),
         "no_such_file.bin")
    gltf("buffer_uri_escapes_folder.gltf", lambda d: d["buffers"][0].update(uri="../../../../../../etc/passwd"),
         "buffers[0].uri")
    gltf("buffer_uri_absolute.gltf", lambda d: d["buffers"][0].update(uri="/etc/passwd"), "buffers[0].uri")
    gltf("buffer_bad_base64.gltf",
         lambda d: d["buffers"][0].update(uri="data:application/octet-stream;base64,@@@not base64@@@"), "buffer")
    gltf("buffer_shorter_than_byteLength.gltf", lambda d: d["buffers"][0].update(byteLength=100000), "buffer")
    gltf("view_beyond_buffer.gltf", lambda d: d["bufferViews"][0].update(byteLength=4096), "bufferView")
    gltf("view_buffer_index.gltf", lambda d: d["bufferViews"][1].update(buffer=7), "buffer")
    gltf("view_offset_beyond_buffer.gltf", lambda d: d["bufferViews"][1].update(byteOffset=1000), "byteOffset")

    # ---- Accessors ----
    gltf("accessor_count_absurd.gltf", lambda d: d["accessors"][0].update(count=2 ** 40), "accessors[0]")
    gltf("accessor_count_beyond_view.gltf", lambda d: d["accessors"][2].update(count=50), "accessors[2]")
    gltf("accessor_component_type.gltf", lambda d: d["accessors"][0].update(componentType=5130), "accessors[0]")
    gltf("accessor_type.gltf", lambda d: d["accessors"][0].update(type="VEC7"), "accessor")
    gltf("accessor_view_index.gltf", lambda d: d["accessors"][1].update(bufferView=42), "accessors[1]")
    gltf("accessor_offset_beyond_view.gltf", lambda d: d["accessors"][1].update(byteOffset=90), "accessors[1]")
    gltf("accessor_stride_too_small.gltf", lambda d: d["bufferViews"][0].update(byteStride=4), "byteStride")
    gltf("accessor_sparse_count.gltf", lambda d: d["accessors"][0].update(
        sparse={"count": 6, "indices": {"bufferView": 2, "componentType": 5123},
                "values": {"bufferView": 0}}), "accessors[0]")
    gltf("accessor_sparse_index_out_of_range.gltf", lambda d: d["accessors"][2].update(count=2, sparse={
        "count": 3, "indices": {"bufferView": 2, "byteOffset": 6, "componentType": 5123},
        "values": {"bufferView": 0}}), "accessors[2]")

    # ---- Meshes ----
    gltf("position_index.gltf",
         lambda d: d["meshes"][0]["primitives"][0]["attributes"].update(POSITION=99), "POSITION")
    gltf("position_wrong_type.gltf",
         lambda d: d["meshes"][0]["primitives"][0]["attributes"].update(POSITION=2), "POSITION")
    gltf("indices_float.gltf", lambda d: d["accessors"][3].update(componentType=5126, count=3), "indices")
    gltf("index_value_out_of_range.gltf", lambda d: None, "indices",
         bin_data=base_bin()[:128] + struct.pack("<6H", 0, 1, 2, 0, 2, 999) + b"\0\0")
    gltf("primitive_mode.gltf", lambda d: d["meshes"][0]["primitives"][0].update(mode=9), "mode")
    nan_pos = [(-1, -1, 0), (float("nan"), -1, 0), (1, 1, 0), (-1, 1, 0)]
    gltf("position_nan.gltf", lambda d: d["accessors"][0].pop("min") and d["accessors"][0].pop("max"),
         "POSITION", bin_data=base_bin(nan_pos))
    inf_pos = [(-1, -1, 0), (1, -1, 0), (1, math.inf, 0), (-1, 1, 0)]
    gltf("position_inf.gltf", lambda d: d["accessors"][0].pop("min") and d["accessors"][0].pop("max"),
         "POSITION", bin_data=base_bin(inf_pos))
    gltf("mesh_no_primitives.gltf", lambda d: d["meshes"][0].update(primitives=[]), "primitives")

    # ---- Node graph ----
    gltf("node_mesh_index.gltf", lambda d: d["nodes"][0].update(mesh=5), "mesh")
    gltf("node_child_index.gltf", lambda d: d["nodes"][0].update(children=[1, 17]), "children")
    gltf("node_cycle.gltf", lambda d: d["nodes"][1].update(children=[0]), "node")
    gltf("node_matrix_nan.gltf", lambda d: d["nodes"][0].update(
        matrix=[1, 0, 0, 0, 0, float("nan"), 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]), "JSON")  # NaN is not JSON
    gltf("node_scale_overflow.gltf", lambda d: d["nodes"][0].update(scale=[1e39, 1e39, 1e39]), "nodes[0]")
    gltf("scene_index.gltf", lambda d: d.update(scene=3), "scene")
    gltf("scene_node_index.gltf", lambda d: d["scenes"][0].update(nodes=[0, 44]), "nodes")

    # ---- Materials, textures, images ----
    gltf("material_index.gltf", lambda d: d["meshes"][0]["primitives"][0].update(material=8), "material")
    gltf("texture_index.gltf",
         lambda d: d["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"].update(index=6), "texture")
    gltf("texture_source_index.gltf", lambda d: d["textures"][0].update(source=3), "source")
    gltf("texture_sampler_index.gltf", lambda d: d["textures"][0].update(sampler=9), "sampler")
    gltf("image_missing_file.gltf", lambda d: d["images"][0].update(uri="missing_texture.png"),
         "missing_texture.png")
    gltf("image_corrupt_png.gltf", lambda d: d["images"][0].update(
        uri=data_uri("image/png", png_rgb(4, 4)[:40] + b"garbage" * 8)), "images[0]")
    gltf("image_uri_escapes_folder.gltf", lambda d: d["images"][0].update(uri="../../secret.png"), "images[0].uri")
    gltf("alpha_cutoff_nan.gltf", lambda d: d["materials"][0].update(alphaMode="MASK", alphaCutoff=float("nan")),
         "JSON")  # NaN is not JSON
    gltf("alpha_cutoff_negative.gltf", lambda d: d["materials"][0].update(alphaMode="MASK", alphaCutoff=-1),
         "materials[0]")
    gltf("roughness_out_of_range.gltf",
         lambda d: d["materials"][0]["pbrMetallicRoughness"].update(roughnessFactor=7), "roughnessFactor")
    gltf("ior_between_zero_and_one.gltf",
         lambda d: d["materials"][0].update(extensions={"KHR_materials_ior": {"ior": 0.5}}),
         "extensions.KHR_materials_ior.ior")
    gltf("specular_factor_out_of_range.gltf",
         lambda d: d["materials"][0].update(extensions={"KHR_materials_specular": {"specularFactor": 2}}),
         "extensions.KHR_materials_specular.specularFactor")
    gltf("specular_texture_index.gltf",
         lambda d: d["materials"][0].update(
             extensions={"KHR_materials_specular": {"specularColorTexture": {"index": 5}}}),
         "specularColorTexture")

    # ---- Extensions, cameras, lights ----
    gltf("extension_required_unsupported.gltf",
         lambda d: d.update(extensionsRequired=["KHR_draco_mesh_compression"],
                            extensionsUsed=["KHR_draco_mesh_compression"]), "KHR_draco_mesh_compression")
    gltf("camera_yfov_zero.gltf", lambda d: d["cameras"][0]["perspective"].update(yfov=0), "cameras[0]")
    gltf("camera_type.gltf", lambda d: d["cameras"][0].update(type="fisheye"), "camera")
    gltf("light_index.gltf",
         lambda d: d["nodes"][2]["extensions"]["KHR_lights_punctual"].update(light=4), "light")
    gltf("light_intensity_negative.gltf",
         lambda d: d["extensions"]["KHR_lights_punctual"]["lights"][0].update(intensity=-5), "intensity")

    with open(os.path.join(HERE, "expected.json"), "w") as f:
        json.dump(out, f, indent=1, sort_keys=True)
        f.write("\n")
    print("%d malformed files" % len(out))


if __name__ == "__main__":
    main()
