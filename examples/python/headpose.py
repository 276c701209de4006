#!/usr/bin/env python3
"""Head pose of every face in still images, with the slface package (pip install ./python).

    python3 headpose.py IMAGE...

Reads binary PPM (P6) and PGM (P5) with numpy alone; other formats (PNG, JPEG, ...) through
OpenCV's Python bindings when they are installed (Debian: python3-opencv). Prints one CSV line
per face: image,face,x,y,w,h,yaw,pitch,roll. Exit 0 even when an image has no face; 1 when an
image cannot be read or analysed.
"""

import sys

import slface


def load_image(path):
    """(pixels, format) of an image file."""
    with open(path, "rb") as f:
        magic = f.read(2)
    if magic in (b"P5", b"P6"):
        return slface.read_pnm(path), None  # RGB or grey
    try:
        import cv2
    except ImportError:
        raise ValueError("only binary PPM/PGM can be read without OpenCV's Python bindings (python3-opencv)")
    image = cv2.imread(path, cv2.IMREAD_COLOR)
    if image is None:
        raise ValueError("not an image OpenCV can read")
    return image, "bgr"


def main(argv):
    if len(argv) < 2 or argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if len(argv) >= 2 else 1
    status = 0
    print("image,face,x,y,w,h,yaw,pitch,roll")
    with slface.Analyzer() as analyzer:
        for path in argv[1:]:
            try:
                image, fmt = load_image(path)
                faces = analyzer.analyze_image(image, fmt)
            except (OSError, ValueError, slface.Error) as e:
                print("headpose.py: %s: %s" % (path, e), file=sys.stderr)
                status = 1
                continue
            for i, (box, pose) in enumerate(zip(faces.boxes, faces.pose)):
                print("%s,%d,%.0f,%.0f,%.0f,%.0f,%.2f,%.2f,%.2f" % ((path, i) + tuple(box) + tuple(pose)))
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv))
