"""ctest capi_symbols: libslface_c.so exports exactly the functions its header declares
(capi/include/slface/slface.h, through the version script capi/slface_c.map), and every
function of the first header (tests/capi_v1/slface/slface.h) is still among them.

    python3 capi_symbols.py SOURCE_DIR LIBSLFACE_C
"""
import pathlib
import re
import subprocess
import sys

source, library = pathlib.Path(sys.argv[1]), sys.argv[2]


def declared(header):
    text = header.read_text()
    return set(re.findall(r"SLFACE_C_API\s[^;(]*?\b(slface_\w+)\s*\(", text))


current = declared(source / "capi/include/slface/slface.h")
first = declared(source / "tests/capi_v1/slface/slface.h")
nm = subprocess.run(["nm", "-D", "--defined-only", library], capture_output=True, text=True, check=True)
exported = {line.split()[-1] for line in nm.stdout.splitlines() if line.strip()}
exported = {s.split("@")[0] for s in exported}
problems = []
for name in sorted(current - exported):
    problems.append(f"declared in slface.h but not exported: {name} (add it to capi/slface_c.map)")
for name in sorted(exported - current):
    problems.append(f"exported but not declared in slface.h: {name}")
for name in sorted(first - current):
    problems.append(f"a function of the first header is gone: {name}")
print(f"{len(current)} functions declared, {len(exported)} exported, {len(first)} of the first header")
for p in problems:
    print(p)
sys.exit(1 if problems else 0)
