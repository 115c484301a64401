#!/usr/bin/env python3
"""Write docs/scenario-keys.md from the scenario schema (run in the rins environment:
``source install/setup.bash && .venv/bin/python tools/gen_keys_doc.py``)."""
from pathlib import Path

from rins_tools.scenario import keys_markdown

target = Path(__file__).resolve().parents[1] / "docs" / "scenario-keys.md"
target.write_text(keys_markdown())
print(f"wrote {target}")
