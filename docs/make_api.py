"""Builds the API reference of ``afsnc_drake`` (HTML) from its docstrings with pdoc.

Usage (from the repository root, with the ``docs`` extra installed:
``pip install -e ".[docs]"``)::

    python docs/make_api.py [--out out/api]

then open ``out/api/index.html``. Docstrings are read in the Google format. Every public
module of the package is documented, not only the names the package re-exports (pdoc
alone follows ``afsnc_drake.__all__``, which lists classes and functions, not modules).
The generated HTML is not committed.
"""

import argparse
import pkgutil
import sys
from pathlib import Path

#: Subpackages that hold data files only (URDFs, scenario YAML, the C source).
DATA_PACKAGES = ("afsnc_drake.models", "afsnc_drake.scenarios", "afsnc_drake.csrc")


def public_modules():
    """The names of the package and of each of its public modules, in a stable order.

    Private modules (a name starting with ``_``: ``__main__``, the compiled ``_step``)
    and the data-only subpackages are left out.

    Returns:
        A list of dotted module names, ``afsnc_drake`` first.
    """
    import afsnc_drake

    names = []
    for info in pkgutil.walk_packages(afsnc_drake.__path__, "afsnc_drake."):
        leaf = info.name.rpartition(".")[2]
        if leaf.startswith("_") or info.name.startswith(DATA_PACKAGES):
            continue
        names.append(info.name)
    return ["afsnc_drake"] + sorted(names)


def build(out_dir):
    """Writes the API reference into ``out_dir`` (created if missing).

    Args:
        out_dir: the output folder; ``out_dir/index.html`` is the entry page and each
            module gets ``afsnc_drake/<layer>/<module>.html``.

    Returns:
        The list of module names documented.
    """
    import pdoc
    import pdoc.render

    modules = public_modules()
    pdoc.render.configure(docformat="google", footer_text="afsnc_drake API reference")
    # pdoc walks a layer package's modules itself (naming them again would document them
    # twice); the top package lists only its public names in __all__, so each layer is named.
    layers = [m for m in modules if m.count(".") <= 1]
    pdoc.pdoc(*layers, output_directory=Path(out_dir))
    return modules


def main(argv=None):
    """``python docs/make_api.py [--out DIR]``.

    Args:
        argv: command-line arguments (default: ``sys.argv[1:]``).

    Returns:
        The exit status (0).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/api", help="output folder (default: out/api)")
    args = parser.parse_args(argv)
    modules = build(args.out)
    print(f"wrote the API reference of {len(modules)} modules to {args.out}/index.html")
    return 0


if __name__ == "__main__":
    sys.exit(main())
