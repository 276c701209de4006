"""ctest capi_v1_frozen: tests/capi_v1/slface/slface.h is byte for byte the C header of commit
4068950 (the last before issue 10). Exit 77 (skipped) without git or without that history (a
tarball, a shallow clone).

    python3 check_frozen.py SOURCE_DIR
"""
import pathlib
import shutil
import subprocess
import sys

source = pathlib.Path(sys.argv[1])
if not shutil.which("git"):
    print("no git: skipped")
    sys.exit(77)
released = subprocess.run(["git", "-C", str(source), "show", "4068950:capi/include/slface/slface.h"],
                          capture_output=True)
if released.returncode != 0:
    print("commit 4068950 is not in this repository's history: skipped")
    sys.exit(77)
frozen = (source / "tests/capi_v1/slface/slface.h").read_bytes()
if frozen != released.stdout:
    print("tests/capi_v1/slface/slface.h differs from git show 4068950:capi/include/slface/slface.h")
    sys.exit(1)
print("tests/capi_v1/slface/slface.h is the released v1 header")
