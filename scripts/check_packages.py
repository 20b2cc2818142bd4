#!/usr/bin/env python3
"""Every workspace crate's package holds the files its code reads at compile time.

`cargo package --workspace` without `--no-verify` proves this by building every package
from its archive, which rebuilds the whole dependency tree in a profile of its own (about
15 minutes of the CI run on 2 cores). This check proves the part that can go wrong in this
workspace at a fraction of the cost: for every crate, the files `cargo package --list`
names (its library, binaries and build script) are scanned for `include_str!("...")`, `include_bytes!("...")` and
`#[path = "..."]` with literal paths, and each path, resolved against the file that names
it, must be in the list (a file outside the crate, or one its `exclude` drops, is not).

    python3 scripts/check_packages.py
"""
import json
import os
import re
import subprocess
import sys

PATTERN = re.compile(r'(?:include_str!|include_bytes!)\(\s*"([^"]+)"\s*\)|#\[path\s*=\s*"([^"]+)"\]')


def main():
    meta = json.loads(subprocess.run(
        ["cargo", "metadata", "--no-deps", "--format-version", "1"],
        check=True, capture_output=True, text=True).stdout)
    missing = []
    for pkg in meta["packages"]:
        root = os.path.dirname(pkg["manifest_path"])
        listed = subprocess.run(
            ["cargo", "package", "--list", "--allow-dirty", "-p", pkg["name"]],
            check=True, capture_output=True, text=True).stdout.split()
        files = set(listed)
        scanned = 0
        for rel in listed:
            # what a package build compiles: its library, binaries and build script (as
            # `cargo package`'s verification, which builds neither tests nor examples)
            if not rel.endswith(".rs") or rel.split("/")[0] in ("tests", "benches", "examples"):
                continue
            scanned += 1
            with open(os.path.join(root, rel), encoding="utf-8") as f:
                text = f.read()
            for m in PATTERN.finditer(text):
                target = m.group(1) or m.group(2)
                # both are relative to the directory of the file that names them (for
                # #[path]: as this workspace uses it, in crate-root files)
                base = os.path.dirname(rel)
                resolved = os.path.normpath(os.path.join(base, target))
                if resolved not in files:
                    missing.append(f"{pkg['name']}: {rel} reads {target} ({resolved}), "
                                   "which its package does not hold")
        print(f"{pkg['name']}: {len(files)} files packaged, {scanned} Rust files of its build scanned")
    for m in missing:
        print("MISSING", m)
    sys.exit(1 if missing else 0)


if __name__ == "__main__":
    main()
