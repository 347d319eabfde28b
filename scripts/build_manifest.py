"""Rebuild toolsub/resources/data_manifest.tsv from a verified copy of the released data.

Maintainers run this when the data release changes:

    python scripts/build_manifest.py ../shared/toolsub-data > toolsub/resources/data_manifest.tsv

The source must carry MANIFEST.sha256 (sha256sum format) and REDUCED_POINT_CLOUDS.tsv (the
training clouds it holds in reduced form, with their original point counts). The project's
manifest lists every upstream file with its checksum; reduced clouds also get their original
point count, which is how a full-size original fetched from upstream is recognised.
"""

import csv
import sys
from pathlib import Path

# Files of the shared copy itself, not of the upstream release.
NOT_UPSTREAM = {"MANIFEST.sha256", "README.md", "REDUCED_POINT_CLOUDS.tsv"}


def main(source: Path) -> None:
    originals = {}
    with open(source / "REDUCED_POINT_CLOUDS.tsv", newline="") as fh:
        for row in csv.DictReader(fh, delimiter="\t"):
            originals[row["path"]] = row["original_points"]
    print("# path\tsha256\toriginal_points (reduced training clouds only: see toolsub/fetch.py)")
    entries = []
    for line in (source / "MANIFEST.sha256").read_text().splitlines():
        digest, path = line.split(None, 1)
        entries.append((path.lstrip("*"), digest))
    for path, digest in sorted(entries):
        if path not in NOT_UPSTREAM:
            print(f"{path}\t{digest}\t{originals.get(path, '')}")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
