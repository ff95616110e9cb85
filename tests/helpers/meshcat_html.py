"""Reads the commands inlined in a Meshcat StaticHtml replay, without a browser.

Drake's StaticHtml inlines each Meshcat command as a base64 ``data:`` URI of a msgpack
message (``fetch("data:application/octet-binary;base64,...")``). This module decodes
them with a small msgpack reader written from the msgpack specification, so the tests
do not depend on Drake's own encoder to check what it encoded.
"""

import base64
import re
import struct

_DATA_URI = re.compile(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)')


class _Reader:
    def __init__(self, data):
        self.data = data
        self.pos = 0

    def take(self, n):
        chunk = self.data[self.pos : self.pos + n]
        if len(chunk) != n:
            raise ValueError("truncated msgpack data")
        self.pos += n
        return chunk

    def unpack(self, fmt):
        return struct.unpack(">" + fmt, self.take(struct.calcsize(">" + fmt)))[0]

    def array(self, n):
        return [self.value() for _ in range(n)]

    def map(self, n):
        out = {}
        for _ in range(n):
            key = self.value()
            out[key] = self.value()
        return out

    def ext(self, n):
        return ("ext", self.unpack("b"), self.take(n))

    def value(self):
        b = self.take(1)[0]
        if b <= 0x7F:
            return b
        if 0x80 <= b <= 0x8F:
            return self.map(b & 0x0F)
        if 0x90 <= b <= 0x9F:
            return self.array(b & 0x0F)
        if 0xA0 <= b <= 0xBF:
            return self.take(b & 0x1F).decode()
        if b >= 0xE0:
            return b - 0x100
        simple = {0xC0: None, 0xC2: False, 0xC3: True}
        if b in simple:
            return simple[b]
        sized = {
            0xC4: ("B", "bin"),
            0xC5: ("H", "bin"),
            0xC6: ("I", "bin"),
            0xD9: ("B", "str"),
            0xDA: ("H", "str"),
            0xDB: ("I", "str"),
            0xDC: ("H", "array"),
            0xDD: ("I", "array"),
            0xDE: ("H", "map"),
            0xDF: ("I", "map"),
            0xC7: ("B", "ext"),
            0xC8: ("H", "ext"),
            0xC9: ("I", "ext"),
        }
        if b in sized:
            fmt, kind = sized[b]
            n = self.unpack(fmt)
            if kind == "bin":
                return self.take(n)
            if kind == "str":
                return self.take(n).decode()
            return getattr(self, kind)(n)
        numbers = {
            0xCA: "f",
            0xCB: "d",
            0xCC: "B",
            0xCD: "H",
            0xCE: "I",
            0xCF: "Q",
            0xD0: "b",
            0xD1: "h",
            0xD2: "i",
            0xD3: "q",
        }
        if b in numbers:
            return self.unpack(numbers[b])
        fixext = {0xD4: 1, 0xD5: 2, 0xD6: 4, 0xD7: 8, 0xD8: 16}
        if b in fixext:
            return self.ext(fixext[b])
        raise ValueError(f"unsupported msgpack byte 0x{b:02x}")


def unpack(data):
    """Decodes one msgpack message."""
    return _Reader(data).value()


def commands(html):
    """The Meshcat commands (dicts) inlined in a StaticHtml page, in order."""
    return [unpack(base64.b64decode(m.group(1))) for m in _DATA_URI.finditer(html)]


def animation_tracks(html):
    """{(path, property): [(frame, value), ...]} of the page's ``set_animation``
    commands (frames are integers at the clip's fps), and that fps."""
    tracks, fps = {}, None
    for cmd in commands(html):
        if cmd.get("type") != "set_animation":
            continue
        for anim in cmd["animations"]:
            clip = anim["clip"]
            fps = clip["fps"]
            for track in clip["tracks"]:
                keys = [(k["time"], k["value"]) for k in track["keys"]]
                tracks[(anim["path"], track["name"])] = keys
    return tracks, fps
