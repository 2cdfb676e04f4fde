"""Re-point the ros-jazzy-* wheels' exported CMake targets at this interpreter.

The wheels were built on a machine whose Python lived in /opt/python/cp311-cp311; their
*Export.cmake files still name its include directories, so generating any interface package
fails with "includes non-existent path". Rewriting them once per venv is idempotent.
"""
import pathlib
import sys
import sysconfig

import numpy

WHEEL_PYTHON_INCLUDE = "/opt/python/cp311-cp311/include/python3.11"
WHEEL_NUMPY_INCLUDE = "/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include"


def main() -> int:
    prefix = pathlib.Path(sys.prefix)
    replacements = {
        WHEEL_PYTHON_INCLUDE: sysconfig.get_paths()["include"],
        WHEEL_NUMPY_INCLUDE: numpy.get_include(),
    }
    changed = 0
    for path in sorted(prefix.glob("share/*/cmake/*.cmake")):
        text = path.read_text()
        new = text
        for old, repl in replacements.items():
            new = new.replace(old, repl)
        if new != text:
            path.write_text(new)
            changed += 1
    print(f"fix_wheel_cmake: re-pointed {changed} CMake export file(s) under {prefix}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
