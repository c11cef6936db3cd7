#!/usr/bin/env python3
"""Checks that screenshots are not blank, independently of the code that took them.

Usage: check_png.py IMAGE.png [...]

Decodes each PNG with the standard library only (zlib; 8-bit RGB or RGBA, non-interlaced, as
Bevy writes them) and requires (1) a luminance standard deviation of at least 2 levels and
(2) at least 0.2 % of pixels farther than 24 levels from the most common colour (the
background). Prints one line per image; exits 1 if any image fails or cannot be read.
"""

import struct
import sys
import zlib
from collections import Counter

MIN_LUMA_STD = 2.0
MIN_FOREGROUND = 0.002


def decode(path):
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("not a PNG file")
    pos, idat, header = 8, [], None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        body = data[pos + 8 : pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
    if header is None:
        raise ValueError("no IHDR chunk")
    width, height, depth, color, _, _, interlace = header
    channels = {2: 3, 6: 4}.get(color)
    if depth != 8 or channels is None or interlace != 0:
        raise ValueError(f"unsupported PNG (depth {depth}, colour type {color}, interlace {interlace})")
    raw = zlib.decompress(b"".join(idat))
    stride = width * channels
    rows, previous = [], bytearray(stride)
    for y in range(height):
        start = y * (stride + 1)
        kind, line = raw[start], bytearray(raw[start + 1 : start + 1 + stride])
        if kind == 1:  # Sub
            for i in range(channels, stride):
                line[i] = (line[i] + line[i - channels]) & 0xFF
        elif kind == 2:  # Up
            for i in range(stride):
                line[i] = (line[i] + previous[i]) & 0xFF
        elif kind == 3:  # Average
            for i in range(stride):
                left = line[i - channels] if i >= channels else 0
                line[i] = (line[i] + ((left + previous[i]) >> 1)) & 0xFF
        elif kind == 4:  # Paeth
            for i in range(stride):
                a = line[i - channels] if i >= channels else 0
                b = previous[i]
                c = previous[i - channels] if i >= channels else 0
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                predictor = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + predictor) & 0xFF
        elif kind != 0:
            raise ValueError(f"bad filter type {kind} on row {y}")
        rows.append(line)
        previous = line
    return width, height, channels, rows


def stats(width, height, channels, rows):
    n = width * height
    total = total2 = 0.0
    colours = Counter()
    for line in rows:
        for x in range(0, width * channels, channels):
            r, g, b = line[x], line[x + 1], line[x + 2]
            luma = (r + g + b) / 3.0
            total += luma
            total2 += luma * luma
            colours[(r, g, b)] += 1
    mean = total / n
    std = max(total2 / n - mean * mean, 0.0) ** 0.5
    background, _ = colours.most_common(1)[0]
    far = sum(
        count
        for colour, count in colours.items()
        if any(abs(colour[k] - background[k]) > 24 for k in range(3))
    )
    return std, far / n


def main(paths):
    if not paths:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    failed = 0
    for path in paths:
        try:
            width, height, channels, rows = decode(path)
            std, foreground = stats(width, height, channels, rows)
        except (OSError, ValueError, zlib.error) as error:
            print(f"FAIL {path}: {error}")
            failed += 1
            continue
        ok = std >= MIN_LUMA_STD and foreground >= MIN_FOREGROUND
        verdict = "ok  " if ok else "FAIL"
        print(
            f"{verdict} {path}: {width}x{height}, luminance deviation {std:.1f}, "
            f"{100 * foreground:.1f} % foreground"
        )
        failed += not ok
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
