"""Text labels in Meshcat: Meshcat has no text primitive, so a label is a flat, unlit,
textured quad (an embedded glTF with the text rendered to a PNG by Pillow in matplotlib's
DejaVu Sans Bold), held in memory, so it is part of the scene and of a StaticHtml replay.

Typical use::

    set_label(meshcat, "/drake/labels/afsnc", "AFSNC", Rgba(0.17, 0.63, 0.17, 1.0),
              position=(0.0, -0.2, 2.5), height=0.12)
"""

import base64
import io
import json
import typing

import numpy as np
import numpy.typing as npt
from pydrake.common import MemoryFile
from pydrake.geometry import InMemoryMesh, Mesh, Meshcat, Rgba
from pydrake.math import RigidTransform


def _text_png(
    text: str, rgb: tuple[float, float, float], height_px: int = 96
) -> tuple[bytes, float]:
    """PNG bytes of ``text`` in colour ``rgb`` (0..1) on a transparent background, and
    the image's width / height."""
    import matplotlib
    from PIL import Image, ImageDraw, ImageFont

    font_path = matplotlib.get_data_path() + "/fonts/ttf/DejaVuSans-Bold.ttf"
    font = ImageFont.truetype(font_path, int(height_px * 0.75))
    left, top, right, bottom = font.getbbox(text)
    pad = height_px // 8
    width = int(right - left) + 2 * pad  # (getbbox gives ints; Pillow's types say float)
    # Power-of-two-friendly sizes are not required by WebGL 2; keep it tight.
    image = Image.new("RGBA", (width, height_px), (255, 255, 255, 0))
    draw = ImageDraw.Draw(image)
    fill = tuple(int(round(255 * c)) for c in rgb) + (255,)
    draw.text((pad - left, (height_px - (bottom - top)) // 2 - top), text, font=font, fill=fill)
    buf = io.BytesIO()
    image.save(buf, format="PNG")
    return buf.getvalue(), width / height_px


def _label_gltf(png: bytes, aspect: float, height: float) -> str:
    """An embedded glTF 2.0 of one unlit, textured, double-sided quad, ``height`` m tall
    and ``aspect * height`` wide, in the x-z plane facing -y (Drake's frame; Drake reads
    glTF as y-up, so the quad is written in glTF axes: x right, y up, z towards -y)."""
    w, h = aspect * height, height
    # glTF (x, y, z) = Drake (x, z, -y).
    positions = np.array([[0, 0, 0], [w, 0, 0], [w, h, 0], [0, h, 0]], np.float32)
    normals = np.tile(np.array([0, 0, 1], np.float32), (4, 1))
    uvs = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32)
    indices = np.array([0, 1, 2, 0, 2, 3], np.uint16)
    blobs = [positions.tobytes(), normals.tobytes(), uvs.tobytes(), indices.tobytes()]
    offsets = np.cumsum([0] + [len(b) for b in blobs])
    data = b"".join(blobs)
    views = [
        {"buffer": 0, "byteOffset": int(offsets[i]), "byteLength": len(blobs[i])} for i in range(4)
    ]
    gltf = {
        "asset": {"version": "2.0", "generator": "afsnc_drake"},
        "extensionsUsed": ["KHR_materials_unlit"],
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [
            {
                "primitives": [
                    {
                        "attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2},
                        "indices": 3,
                        "material": 0,
                    }
                ]
            }
        ],
        "materials": [
            {
                "pbrMetallicRoughness": {
                    "baseColorTexture": {"index": 0},
                    "metallicFactor": 0.0,
                    "roughnessFactor": 1.0,
                },
                "alphaMode": "BLEND",
                "doubleSided": True,
                "extensions": {"KHR_materials_unlit": {}},
            }
        ],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"magFilter": 9729, "minFilter": 9729}],
        "images": [{"uri": "data:image/png;base64," + base64.b64encode(png).decode()}],
        "buffers": [
            {
                "byteLength": len(data),
                "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode(),
            }
        ],
        "bufferViews": views,
        "accessors": [
            {
                "bufferView": 0,
                "componentType": 5126,
                "count": 4,
                "type": "VEC3",
                "min": [0.0, 0.0, 0.0],
                "max": [float(w), float(h), 0.0],
            },
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"},
        ],
    }
    return json.dumps(gltf)


def set_label(
    meshcat: Meshcat,
    path: str,
    text: object,
    color: Rgba,
    position: npt.ArrayLike,
    height: float = 0.12,
    max_width: float | None = None,
) -> None:
    """Draws ``text`` as a flat label in the x-z plane (readable from -y) at ``path``.

    Meshcat has no text primitive; the label is a textured quad (an embedded glTF held
    in memory, so no file has to outlive the call), part of the scene and of a
    StaticHtml replay.

    Args:
        meshcat: the Meshcat.
        path: Meshcat path of the label.
        text: the text.
        color: an Rgba (its alpha is ignored).
        position: (3,) world position of the label's lower-left corner (m).
        height: label height (m).
        max_width: optional width limit (m): a longer label is drawn smaller.
    """
    png, aspect = _text_png(str(text), (color.r(), color.g(), color.b()))
    height = float(height)
    if max_width is not None:
        height = min(height, float(max_width) / aspect)
    gltf = _label_gltf(png, aspect, height)
    mesh = Mesh(InMemoryMesh(mesh_file=MemoryFile(gltf, ".gltf", "label.gltf")))
    meshcat.SetObject(path, mesh)
    # (Any: pydrake's stubs spell arrays as ndarray[float64[3, 1]], which numpy's do not match)
    p_WL: typing.Any = np.asarray(position, dtype=float)
    meshcat.SetTransform(path, RigidTransform(p_WL))
