"""Write docs/config.md, the reference of every config key (section, key, default,
allowed values, meaning and unit), from the pydantic models of ``cdem/spec.py``:

    python scripts/config_reference.py            # writes docs/config.md
    python scripts/config_reference.py --check    # exit 1 if docs/config.md is stale

``tests/unit/test_spec.py`` runs the check, so the reference follows the code.
"""

import argparse
import sys
from pathlib import Path

from cdem.spec import reference_markdown

OUT = Path(__file__).resolve().parents[1] / "docs" / "config.md"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    text = reference_markdown()
    if args.check:
        stale = not OUT.exists() or OUT.read_text(encoding="utf-8") != text
        print(f"{OUT}: {'stale: run python scripts/config_reference.py' if stale else 'ok'}")
        sys.exit(1 if stale else 0)
    OUT.write_text(text, encoding="utf-8")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
