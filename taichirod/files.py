"""Files that a reader, or a killed run, sees whole: the old version or the new, never half."""
import csv
import io
import json
import os
from pathlib import Path


def replace_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (a temporary file beside it, then os.replace)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, newline="")
    os.replace(tmp, path)


def write_csv(path: Path, rows: list[dict], columns: list[str]) -> None:
    """rows as a CSV table of ``columns`` at path (replace_text), floats to 6 significant digits."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns)
    w.writeheader()
    for row in rows:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    replace_text(path, buf.getvalue())


def read_summary(path: Path, flag: str) -> dict:
    """A run's summary.json at path, or a one-line ValueError naming flag and the file: missing,
    damaged (not JSON), or without the run's scene."""
    if not path.exists():
        raise ValueError(f"{flag}: {path.parent} holds no run (no {path.name})")
    try:
        summary = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{flag}: {path} is damaged, not the JSON a run writes ({e})") from None
    if not isinstance(summary, dict) or not isinstance(summary.get("scene"), dict):
        raise ValueError(f"{flag}: {path} is not the summary of a run (it has no scene)")
    return summary
