"""A generic MCAP log of any system: one JSON topic ``/{component}`` per component with all its
outputs (what a run of a foreign SSP gets, where no platoon topics exist)."""

from __future__ import annotations

import json
from pathlib import Path

from mcap.writer import CompressionType, Writer

from .orchestrator import RunResult
from .outputs import AtomicFile
from .system import System


def _vec(n: int) -> dict:
    return {"type": "array", "items": {"type": "number"}, "minItems": n, "maxItems": n}


def _object(props: dict) -> dict:
    return {"type": "object", "properties": props, "required": list(props)}


class OutputsLogger:
    """Generic log of any system: one JSON topic ``/{component}`` per component with all its outputs."""

    every = 1

    def __init__(self, path: str | Path, every: int = 10):
        self.path, self.every = Path(path), every
        self._writer = None

    def start(self, system: System, t0: float, h: float, n_steps: int) -> None:
        self._atomic = AtomicFile(self.path)
        self._file = self._atomic.open()
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="uav-platoon-cosim")
        self._ch = {}
        for name, c in system.components.items():
            props = {"t": {"type": "number"}}
            for v in c.of("output"):
                props[v.name] = _vec(v.size) if v.size > 1 else {"type": "number"}
            sid = self._writer.register_schema(f"cosim.{name}", "jsonschema", json.dumps(_object(props)).encode())
            self._ch[name] = (self._writer.register_channel(f"/{name}", "json", sid), c)

    def observe(self, k: int, t: float, system: System) -> None:
        ns = int(round(t * 1e9))
        for ch, c in self._ch.values():
            msg = {"t": t}
            for name, arr in c.outputs.items():
                msg[name] = arr.tolist() if arr.size > 1 else float(arr[0])
            self._writer.add_message(ch, log_time=ns, data=json.dumps(msg).encode(), publish_time=ns)

    def finish(self, result: RunResult) -> None:
        if self._writer is not None:
            try:
                self._writer.add_metadata("run", {"status": result.status, "t_end": repr(result.t_end)})
                self._writer.finish()
                self._file.close()
                self._atomic.commit()
            finally:
                if not self._file.closed:
                    self._file.close()
                self._writer = None
