"""A byte patch of pythonfmu's and pythonfmu3's export library: their exit-time use-after-free.

pythonfmu 0.7.0's export library (``libpythonfmu-export.so``, linux64) keeps its interpreter guard in
a namespace-scope ``std::shared_ptr<PyState> pyState``. At process exit the C++ exit handlers destroy
it first (releasing the PyState), then the library's ``__attribute__((destructor))``
``finalizePythonInterpreter()`` runs ``pyState = nullptr`` on the destroyed object: it decrements a
reference count inside the freed block and, when that count reads 1, calls through its freed vtable.
glibc reports the corrupted heap later ("corrupted double-linked list", SIGABRT, exit 134; about 1
run in 10 of a libcosim run of our SSP here; valgrind: "Invalid read of size 4 at
finalizePythonInterpreter ... inside a block of size 128 free'd by __run_exit_handlers"). On Linux
the static destructor already releases the PyState, at exit and at dlclose, so the fixed library
returns from ``finalizePythonInterpreter`` at once (its first instruction after ``endbr64``
becomes ``ret``). Applied only to the exact binary analysed (its SHA-256) with the expected bytes.

The patch is applied to every Python FMU ``cosim build-fmus`` writes (the fixed library replaces the
original inside the ``.fmu``). ``COSIM_PYTHONFMU_EXIT_FIX=0`` in the environment turns it off (the FMUs
then carry the library as pythonfmu ships it, and about one libcosim run in ten aborts at exit).
"""

from __future__ import annotations

import hashlib
import os

#: the environment switch: "0" builds the FMUs with pythonfmu's library unchanged
SWITCH = "COSIM_PYTHONFMU_EXIT_FIX"

EXIT_FIX = {
    # sha256 of libpythonfmu-export.so: (file offset, bytes expected there, bytes written)
    "4be156a552c16f30eb4395805c59855d8d4086056d0f165442565f6c5fbac0c9": (
        0x2F7E4,
        b"\x55\x66\x0f\xef",
        b"\xc3\x66\x0f\xef",
    ),
    # pythonfmu3 0.3.4 (x86_64-linux) has the same code: finalizePythonInterpreter starts with push %rbx
    "53fd71ba834c18dea2df15d7e67b3a42441e7a607757cb5ac825ff98b505b580": (
        0x1B7C0,
        b"\x53\x48\x8b\x1d",
        b"\xc3\x48\x8b\x1d",
    ),
}


def fix_exit(binary: bytes) -> bytes:
    """``binary`` with pythonfmu's exit-time use-after-free fixed (:data:`EXIT_FIX`), else unchanged
    (unknown binary, unexpected bytes, or the switch :data:`SWITCH` set to ``0``)."""
    if os.environ.get(SWITCH, "1") == "0":
        return binary
    fix = EXIT_FIX.get(hashlib.sha256(binary).hexdigest())
    if fix is None:
        return binary
    offset, expected, patched = fix
    if binary[offset : offset + len(expected)] != expected:
        return binary
    return binary[:offset] + patched + binary[offset + len(patched) :]
