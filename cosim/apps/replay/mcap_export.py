"""A recorded run as an MCAP file, for Foxglove (or any MCAP reader: ROS 2's rosbag2 reads
MCAP too): one channel per component (``/plant``, ``/adm``, ...), one JSON message per record
instant stamped with the simulated time, every recorded signal of that component a number in
it (``q[1]``, ``F_contact_B[3]``, ... in the FMUs' SI units).

Why MCAP rather than rerun's .rrd: MCAP is an open, documented container that Foxglove, the
ROS 2 tools and plain Python read, written here by the small pure-Python ``mcap`` package; an
.rrd file is read by the rerun viewer of its own version and needs a much larger SDK.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def write_mcap(run_folder: Path, out: Path) -> dict[str, int]:
    """Write the run's recording.npz into ``out``; returns messages per topic."""
    from mcap.writer import Writer

    with np.load(Path(run_folder) / "recording.npz") as z:
        time = np.array(z["time"])
        by_comp: dict[str, dict[str, np.ndarray]] = {}
        for name in z.files:
            if name == "time" or "." not in name:
                continue
            comp, var = name.split(".", 1)
            by_comp.setdefault(comp, {})[var] = np.array(z[name])
    stamps = np.round(time * 1e9).astype(np.int64)  # ns of simulated time
    counts = {}
    with open(out, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="underwater-cosim")
        for comp, signals in sorted(by_comp.items()):
            schema = {"type": "object", "title": comp,
                      "properties": {v: {"type": "number"} for v in signals}}
            sid = w.register_schema(name=comp, encoding="jsonschema",
                                    data=json.dumps(schema).encode())
            topic = f"/{comp}"
            cid = w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
            names = list(signals)
            cols = np.stack([signals[n] for n in names], axis=1)
            for i, t in enumerate(stamps):
                msg = {n: _finite(x) for n, x in zip(names, cols[i].tolist())}
                w.add_message(channel_id=cid, log_time=int(t), publish_time=int(t),
                              data=json.dumps(msg).encode(), sequence=i)
            counts[topic] = len(stamps)
        w.finish()
    return counts


def _finite(x: float):
    """JSON has no NaN: a sample that is not a number is null."""
    return x if np.isfinite(x) else None
