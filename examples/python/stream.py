#!/usr/bin/env python3
"""Frames you decode yourself, pushed one by one into libslface (slface.Stream), then the
whole video's ELAN tiers: what a player, a camera or another decoder does.

    python3 stream.py VIDEO OUT.eaf [--overwrite]        decode VIDEO with OpenCV (python3-opencv)
    ffmpeg -i VIDEO -f image2pipe -c:v ppm - | python3 stream.py - OUT.eaf --fps 25 [--media VIDEO]

With "-", the frames are binary PPM/PGM images on stdin (numpy alone, no image library); a
"# time_ms=T" comment in a frame's header gives its time, else frame i is at i * 1000 / fps.
Prints each frame's smoothed pose as soon as it is final (the stream's latency behind the
newest frame), then writes OUT.eaf (never replacing it unless --overwrite). Exit 0 on success,
1 with a message on failure.
"""

import sys

import slface


def opencv_frames(path):
    """(BGR frame, time_ms) of a video decoded by OpenCV, its frame rate and frame count."""
    try:
        import cv2
    except ImportError:
        raise SystemExit("stream.py: decoding a video needs OpenCV's Python bindings (python3-opencv); "
                         "or pipe PPM frames in with '-'")
    capture = cv2.VideoCapture(path)
    if not capture.isOpened():
        raise SystemExit("stream.py: cannot open %s" % path)
    fps = capture.get(cv2.CAP_PROP_FPS) or 0.0
    count = max(int(capture.get(cv2.CAP_PROP_FRAME_COUNT)), 0)

    def frames():
        while True:
            ok, frame = capture.read()
            if not ok:
                return
            yield frame, capture.get(cv2.CAP_PROP_POS_MSEC)
    return frames(), fps, count, "bgr"


def stdin_frames(fps):
    def frames():
        for i, (image, comments) in enumerate(slface.read_pnm_stream(sys.stdin.buffer, "stdin")):
            yield image, float(comments["time_ms"]) if "time_ms" in comments else i * 1000.0 / fps
    return frames(), fps, 0, None


def print_frames(frames, start=0):
    """Prints frames start.. of `frames` (a Frames or a Track); returns the next frame number."""
    for i in range(start, len(frames)):
        yaw, pitch, roll = frames.smoothed[i]
        print("%d,%.1f,%d,%.2f,%.2f,%.2f" % (frames.index[i], frames.time_ms[i], frames.has_face[i], yaw, pitch, roll))
    return int(frames.index[-1]) + 1 if len(frames) else None


def parse(argv):
    args, opts, i = [], {"--fps": "25", "--media": None}, 1
    while i < len(argv):
        if argv[i] in opts and i + 1 < len(argv):
            opts[argv[i]] = argv[i + 1]
            i += 2
        elif argv[i] in ("--overwrite", "-h", "--help"):
            opts[argv[i]] = True
            i += 1
        elif argv[i].startswith("--"):
            raise SystemExit("stream.py: unknown option %s" % argv[i])
        else:
            args.append(argv[i])
            i += 1
    if "-h" in opts or "--help" in opts or len(args) != 2:
        print(__doc__.strip(), file=sys.stdout if ("-h" in opts or "--help" in opts) else sys.stderr)
        raise SystemExit(0 if ("-h" in opts or "--help" in opts) else 1)
    return args[0], args[1], float(opts["--fps"]), opts["--media"], "--overwrite" in opts


def main(argv):
    video, eaf, fps, media, overwrite = parse(argv)
    frames, fps, count, fmt = stdin_frames(fps) if video == "-" else opencv_frames(video)
    media = media or (None if video == "-" else video)
    try:
        with slface.Analyzer() as analyzer, analyzer.stream(media, fps, count) as stream:
            print("frame,time_ms,face,yaw,pitch,roll")
            printed = 0  # frames 0 .. printed - 1 are printed
            for image, time_ms in frames:
                stream.push(image, time_ms, fmt)
                printed = print_frames(stream.final(printed)) or printed
            if stream.frames_pushed == 0:
                raise SystemExit("stream.py: no frames")
            latency = stream.latency
            with stream.finish() as track:
                print_frames(track, printed)
                track.write_eaf(eaf, overwrite=overwrite)
                print("%d frames, a face in %d, latency %d frames; wrote %s" % (
                    len(track), track.faces_found, latency, eaf), file=sys.stderr)
    except (ValueError, slface.Error) as e:
        print("stream.py: %s" % e, file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
