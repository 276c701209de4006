#!/usr/bin/env python3
"""A video's ELAN tiers as an .eaf, with the slface package (pip install ./python).

    python3 annotate.py VIDEO OUT.eaf [--overwrite]

Writes the head-pose, head-movement, facial-state and blink tiers (and, with libslface_c 0.2,
the time series beside OUT.eaf), as `slface annotate` does. Shows progress on stderr; Ctrl-C
cancels cleanly. Never replaces an existing OUT.eaf unless --overwrite is given. Exit 0 on
success, 1 with a message on failure.
"""

import os
import sys

import slface


def main(argv):
    args = [a for a in argv[1:] if not a.startswith("--")]
    flags = [a for a in argv[1:] if a.startswith("--")]
    if "--help" in flags or len(args) != 2 or set(flags) - {"--overwrite", "--help"}:
        print(__doc__.strip(), file=sys.stdout if "--help" in flags else sys.stderr)
        return 0 if "--help" in flags else 1
    video, eaf = args
    overwrite = "--overwrite" in flags
    if os.path.exists(eaf) and not overwrite:
        print("annotate.py: %s exists (use --overwrite to replace it)" % eaf, file=sys.stderr)
        return 1

    shown = []

    def progress(done, total):
        shown.append(done)
        if total > 0:
            sys.stderr.write("\r%s: frame %d of %d (%d%%)" % (video, done, total, 100 * done // total))
        else:
            sys.stderr.write("\r%s: frame %d" % (video, done))
        sys.stderr.flush()
        return False

    try:
        with slface.annotate(video, eaf, overwrite=overwrite, progress=progress) as track:
            sys.stderr.write("\n" if shown else "")
            v = track.video
            print("%s: %d frames (%dx%d, %.2f fps, %.1f s), a face in %d; wrote %s" % (
                video, len(track), v.width, v.height, v.fps, v.duration_ms / 1000.0, track.faces_found, eaf))
    except KeyboardInterrupt:
        print("%sannotate.py: cancelled; nothing written" % ("\n" if shown else ""), file=sys.stderr)
        return 1
    except slface.Error as e:
        print("%sannotate.py: %s" % ("\n" if shown else "", e), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
