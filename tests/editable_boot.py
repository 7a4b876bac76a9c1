"""Stand-in for the finder of a setuptools editable install, mapping ``polyshear`` to the
given repository (argv[1]); then ``python -m polyshear argv[2:]`` with the working folder first
on sys.path, as Python started there has it (tests/test_vocabulary.py)."""
import sys, runpy
from importlib.util import spec_from_file_location
from pathlib import Path
ROOT = Path(sys.argv[1])
class Finder:  # what setuptools' editable install appends to sys.meta_path
    @classmethod
    def find_spec(cls, fullname, path=None, target=None):
        if fullname != "polyshear" and not fullname.startswith("polyshear."):
            return None
        base = ROOT.joinpath(*fullname.split("."))
        if (base / "__init__.py").is_file():
            return spec_from_file_location(fullname, base / "__init__.py", submodule_search_locations=[str(base)])
        if base.with_suffix(".py").is_file():
            return spec_from_file_location(fullname, base.with_suffix(".py"))
        return None
sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in getattr(f, "__module__", "")]
sys.meta_path.append(Finder)
sys.path[0] = ""
sys.argv = ["polyshear", *sys.argv[2:]]
runpy.run_module("polyshear", run_name="__main__", alter_sys=True)
