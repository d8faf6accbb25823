"""Radiance RGBE (.hdr) images as NumPy arrays, for the accuracy scripts.

read_hdr(path) -> float32 array (H, W, 3) of linear radiance, row 0 at the
top, as libqmcgi writes them (qmc_image_write_hdr: -Y H +X W, new-style
run-length encoded scanlines or flat ones); EXPOSURE lines divide.
"""
import numpy as np


def read_hdr(path):
    with open(path, "rb") as f:
        data = f.read()
    pos, exposure = 0, 1.0
    while True:  # header lines up to the empty one
        end = data.index(b"\n", pos)
        line = data[pos:end].decode("ascii", "replace")
        pos = end + 1
        if line.startswith("EXPOSURE="):
            exposure *= float(line[9:])
        if line == "":
            break
    end = data.index(b"\n", pos)
    dims = data[pos:end].decode("ascii").split()
    pos = end + 1
    if dims[0] != "-Y" or dims[2] != "+X":
        raise ValueError(f"{path}: unsupported orientation {dims}")
    h, w = int(dims[1]), int(dims[3])
    buf = np.frombuffer(data, dtype=np.uint8, offset=pos)
    rgbe = np.empty((h, w, 4), dtype=np.uint8)
    i = 0
    for y in range(h):
        if w >= 8 and w < 32768 and buf[i] == 2 and buf[i + 1] == 2 and \
                (int(buf[i + 2]) << 8 | int(buf[i + 3])) == w:
            i += 4
            for c in range(4):
                x = 0
                while x < w:
                    n = int(buf[i])
                    i += 1
                    if n > 128:
                        n -= 128
                        rgbe[y, x:x + n, c] = buf[i]
                        i += 1
                    else:
                        rgbe[y, x:x + n, c] = buf[i:i + n]
                        i += n
                    x += n
        else:
            rgbe[y] = buf[i:i + 4 * w].reshape(w, 4)
            i += 4 * w
    e = rgbe[..., 3].astype(np.int32)
    scale = np.where(e > 0, np.ldexp(1.0, e - 136), 0.0)
    rgb = rgbe[..., :3].astype(np.float64) * scale[..., None]
    rgb[e > 0] += 0.5 * scale[e > 0][..., None]  # the centre of the bin
    return (rgb / exposure).astype(np.float32)


def luminance(img):
    return 0.2126 * img[..., 0] + 0.7152 * img[..., 1] + 0.0722 * img[..., 2]
