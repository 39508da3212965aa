"""Generates the Python client of a running wetclutch server with openapi-python-client, and
fails on any generator warning that the allow-list does not name.

The generator's own CLI prints its warnings as free text and exits 0; to judge each warning on
its own this script calls the same entry point the CLI calls (`openapi_python_client.generate`,
pinned in requirements.txt), which returns them as records. The client it writes is the one
`openapi-python-client generate --url URL --config openapi-python-client.yml --meta none`
writes.

Usage: generate_client.py OPENAPI_URL_OR_FILE OUTPUT_DIR
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from openapi_python_client import generate
from openapi_python_client.config import Config, ConfigFile, MetaType
from openapi_python_client.parser.errors import GeneratorError

HERE = Path(__file__).resolve().parent
CONFIG = HERE / "openapi-python-client.yml"
ALLOW_LIST = HERE / "generator-warnings.allow"

# `<openapi_python_client…UntrustedString object at 0x7f…>`: differs from run to run.
OBJECT_REPR = re.compile(r"<[^<>]* at 0x[0-9a-fA-F]+>")


def warning_line(error: GeneratorError) -> str:
    """One line per warning, stable across runs, for the allow-list to match."""
    detail = " ".join((error.detail or "").split())
    line = f"{error.level.value}: {' '.join(error.header.split())} :: {detail}"
    return OBJECT_REPR.sub("<…>", line)


def allowed_patterns() -> list[re.Pattern[str]]:
    patterns = []
    for raw in ALLOW_LIST.read_text(encoding="utf-8").splitlines():
        line = raw.strip()
        if line and not line.startswith("#"):
            patterns.append(re.compile(line))
    return patterns


def main() -> int:
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    url, output = sys.argv[1], Path(sys.argv[2])
    source: str | Path = url if re.match(r"https?://", url) else Path(url)
    config = Config.from_sources(
        ConfigFile.load_from_path(CONFIG),
        MetaType.NONE,
        source,
        "utf-8",
        overwrite=True,
        output_path=output,
    )
    errors = generate(config=config)
    patterns = allowed_patterns()
    used: set[str] = set()
    unexpected = []
    for error in errors:
        line = warning_line(error)
        match = next((p for p in patterns if p.search(line)), None)
        if match is None:
            unexpected.append(line)
        else:
            used.add(match.pattern)
            print(f"allowed generator warning: {line}")
    stale = [p.pattern for p in patterns if p.pattern not in used]
    for line in unexpected:
        print(f"UNEXPECTED generator warning: {line}", file=sys.stderr)
    for pattern in stale:
        print(f"allow-list entry matches no warning (remove it): {pattern}", file=sys.stderr)
    if not (output / "client.py").is_file():
        print(f"the generator wrote no client into {output}", file=sys.stderr)
        return 1
    if unexpected or stale:
        return 1
    print(f"generated {output} from {url} with {len(errors)} allowed warning(s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
