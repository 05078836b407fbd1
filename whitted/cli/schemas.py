"""``whitted schemas``: where whitted's USD schemas are, for a ``pxr`` program that does not import whitted."""

from __future__ import annotations

import argparse


def add_parser(sub) -> None:
    p = sub.add_parser(
        "schemas",
        help="print the folder of whitted's USD schemas (CsgBoolean, WhittedMaterialAPI, ...) for PXR_PLUGINPATH_NAME",
        description="Without whitted's schemas a plain USD reader does not know that CsgBoolean is an Xformable (a CSG "
        "solid's transform is then lost) and drops WhittedMaterialAPI and WhittedRenderSettingsAPI with their fallbacks. "
        "Point PXR_PLUGINPATH_NAME at the folder this prints before pxr is imported (Python) or USD is initialised (C++).",
    )
    p.add_argument("--plugin-path", action="store_true", help="print only the folder (for PXR_PLUGINPATH_NAME)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from whitted.handout.plugin import PLUGIN_VARIABLE, plugin_folder

    from .common import EXIT_OK

    folder = plugin_folder()
    if args.plugin_path:
        print(folder)
        return EXIT_OK
    print(f"whitted's USD schemas are in {folder}")
    print("make them visible to a USD program that does not import whitted (before it loads USD):")
    print(f'    export {PLUGIN_VARIABLE}="{folder}${{{PLUGIN_VARIABLE}:+:${PLUGIN_VARIABLE}}}"')
    print("(a handout holds a copy in usd-plugin/)")
    return EXIT_OK
