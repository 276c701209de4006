#!/usr/bin/env python3
"""Installs the slface package (python/) into a fresh venv, offline, as the README says to:

    python3 -m venv --system-site-packages VENV
    VENV/bin/pip install --no-build-isolation --no-index PACKAGE

    python_venv.py PACKAGE_DIR VENV_DIR

The venv is made anew each run (from this interpreter, which must be Debian's python3 with
python3-venv, python3-setuptools, python3-wheel and python3-numpy). PACKAGE_DIR is copied under
VENV_DIR first, so that setuptools' build files stay out of the source tree. --no-index proves
no package index is needed (numpy comes from the system site-packages). Then `import slface`
must load from the venv's site-packages (not from the source tree) and find $SLFACE_C_LIBRARY.
Exit 0 on success, 1 with a message naming what is missing.
"""

import os
import shutil
import subprocess
import sys


def fail(message):
    print("python_venv: %s" % message, file=sys.stderr)
    sys.exit(1)


def check_prerequisites():
    missing = []
    for module, package in (("venv", "python3-venv"), ("ensurepip", "python3-venv"),
                            ("setuptools", "python3-setuptools"), ("wheel", "python3-wheel"),
                            ("numpy", "python3-numpy")):
        try:
            __import__(module)
        except ImportError:
            missing.append("%s (%s)" % (module, package))
    if missing:
        fail("%s lacks %s: install the Debian packages (scripts/setup.sh)" % (sys.executable, ", ".join(missing)))


def run(command, **kwargs):
    print("+ " + " ".join(command), flush=True)
    done = subprocess.run(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **kwargs)
    print(done.stdout, end="", flush=True)
    if done.returncode != 0:
        fail("%s exited with %d" % (command[0], done.returncode))
    return done.stdout


def main(argv):
    if len(argv) != 3:
        fail("usage: python_venv.py PACKAGE_DIR VENV_DIR")
    package, venv = os.path.abspath(argv[1]), os.path.abspath(argv[2])
    check_prerequisites()
    shutil.rmtree(venv, ignore_errors=True)
    run([sys.executable, "-m", "venv", "--system-site-packages", venv])
    source = os.path.join(venv, "src", "python")
    shutil.copytree(package, source, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
    python = os.path.join(venv, "bin", "python")
    env = {k: v for k, v in os.environ.items() if not k.startswith("PIP_")}
    # As on a fresh machine: no pip configuration file, no cache, no index.
    env.update(PIP_CONFIG_FILE=os.devnull, PIP_NO_CACHE_DIR="1", PIP_DISABLE_PIP_VERSION_CHECK="1", PIP_NO_INPUT="1")
    run([python, "-m", "pip", "install", "--no-build-isolation", "--no-index", source], env=env, cwd=venv)
    where = run([python, "-c", "import slface, sys; print(slface.__file__); print(slface.library_path())"],
                cwd=venv).split("\n")
    site = os.path.join(venv, "lib")
    if not where[0].startswith(site):
        fail("slface was imported from %s, not from the venv's %s" % (where[0], site))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
