"""Skeleton files that arrive over HTTP (a request body or an upload) → a sequence, or a 4xx.

Every refusal is an :class:`~fastapi.HTTPException` with a message that names the input by
the name the client gave it (never a server path). What is checked, in order, and why:

- the bytes' kind (415): images, videos, PDFs and programs are named as such rather than
  failing deep in a parser; NPZ archives and gzip streams may not unpack to more than
  :data:`UNPACK_FACTOR` × the upload cap (a "zip bomb" would otherwise fill the memory);
- the content (422): whatever :func:`pipeline.io.read_sequence` cannot read, with its reason;
- the size (413/422): at most ``max_frames`` frames; coordinates beyond :data:`MAX_METRES`
  are refused (Kinefit works in metres; a file in millimetres would score as nonsense).
  NaN or infinite coordinates are a missing joint, as a sensor reports one.

The file is written to a private temporary folder, under the client's file name only when
that is a plain one (letters, digits, ".", "-", "_"), so that what a dataset's names say
(NTU RGB+D's performer, KIMORE's exercise) is read as from the command line; any other
name ("../../x", "", "a b?") is only ever a label, and the file is called "upload".
"""

from __future__ import annotations

import gzip
import io
import re
import tempfile
import zipfile
import zlib
from pathlib import Path

import numpy as np
from fastapi import HTTPException, Request
from starlette.datastructures import FormData

from pipeline.errors import KinefitError
from pipeline.io import read_sequence
from pipeline.sequence import SkeletonSequence

MAX_METRES = 100.0
MAX_JSON_DEPTH = 32  # a skeleton document is 4 deep (frames → frame → joint → xyz)
UNPACK_FACTOR = 8
MAX_ARCHIVE_MEMBERS = 64
NAME_CHARS = 80
PLAIN_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,79}")
BINARY_KINDS = (  # magic bytes → what the file is, for the refusal's message
    (b"\x89PNG", "a PNG image"),
    (b"\xff\xd8\xff", "a JPEG image"),
    (b"GIF8", "a GIF image"),
    (b"%PDF", "a PDF document"),
    (b"\x7fELF", "a program (ELF)"),
    (b"MZ", "a Windows program"),
    (b"\x1a\x45\xdf\xa3", "a Matroska/WebM video"),
    (b"RIFF", "a RIFF file (AVI video or WAV sound)"),
    (b"SQLite format 3", "an SQLite database"),
)


def label(name: str | None) -> str:
    """A client's file name as a safe label: the last path part, printable, short."""
    base = (name or "").replace("\\", "/").rsplit("/", 1)[-1]
    clean = "".join(c for c in base if c.isprintable()).strip()
    return clean[:NAME_CHARS] if clean not in ("", ".", "..") else "upload"


def given_once(form: FormData, *fields: str) -> None:
    """A form giving one of ``fields`` twice is refused: only the last was read, the
    others dropped without a word (two files, or two exercise names)."""
    for field in fields:
        given = len(form.getlist(field))
        if given > 1:
            what = "one file" if field == "file" else "it once"
            raise HTTPException(422, f"the form gives {field!r} {given} times: send {what}")


async def request_file(request: Request, field: str = "file") -> tuple[str, bytes]:
    """(label, bytes) of a multipart upload's ``field``, or of the raw request body."""
    if request.headers.get("content-type", "").startswith("multipart/form-data"):
        form = await request.form()
        given_once(form, field)
        upload = form.get(field)
        if upload is None or isinstance(upload, str):
            raise HTTPException(422, f"the form needs a file field {field!r}")
        return label(upload.filename), await upload.read()
    return "body", await request.body()


def _kind(data: bytes) -> str | None:
    head = data[:16]
    if head[4:8] == b"ftyp":
        return "an MP4/MOV video"
    return next((what for magic, what in BINARY_KINDS if head.startswith(magic)), None)


def sniff(name: str, data: bytes, max_bytes: int) -> None:
    """Refuse what is plainly not a skeleton file, or would unpack too large."""
    if not data.strip():
        raise HTTPException(422, f"{name}: empty: send a skeleton file (JSON, CSV or NPZ)")
    if len(data) > max_bytes:
        raise HTTPException(413, f"{name}: larger than the {max_bytes // 2**10} KiB limit")
    kind = _kind(data)
    if kind is not None:
        raise HTTPException(415, f"{name}: {kind}, not a skeleton file (JSON, CSV or NPZ)")
    limit = UNPACK_FACTOR * max_bytes
    if data[:4] == b"PK\x03\x04":
        try:
            members = zipfile.ZipFile(io.BytesIO(data)).infolist()
        except (zipfile.BadZipFile, ValueError, OSError) as exc:
            raise HTTPException(422, f"{name}: corrupt NPZ archive ({exc})") from None
        if len(members) > MAX_ARCHIVE_MEMBERS or sum(m.file_size for m in members) > limit:
            raise HTTPException(413, f"{name}: the NPZ archive unpacks to more than the limit")
    elif data[:2] == b"\x1f\x8b":
        try:
            with gzip.GzipFile(fileobj=io.BytesIO(data)) as stream:
                unpacked = len(stream.read(limit + 1))
        except (EOFError, OSError, zlib.error) as exc:
            raise HTTPException(422, f"{name}: corrupt gzip data ({exc})") from None
        if unpacked > limit:
            raise HTTPException(413, f"{name}: the gzip stream unpacks to more than the limit")


def check_sequence(name: str, seq: SkeletonSequence, max_frames: int) -> SkeletonSequence:
    """The limits every sequence from outside must keep (module docstring)."""
    if seq.n_frames > max_frames:
        raise HTTPException(413, f"{name}: {seq.n_frames} frames; at most {max_frames} are taken")
    finite = seq.positions[np.isfinite(seq.positions)]
    if finite.size and np.abs(finite).max() > MAX_METRES:
        raise HTTPException(
            422, f"{name}: coordinates beyond {MAX_METRES:g} m: positions must be in metres"
        )
    if not np.isfinite(seq.positions).any():
        raise HTTPException(422, f"{name}: no joint is seen in any frame")
    return seq


def json_depth(value: object) -> int:
    """Nesting depth of decoded JSON (lists and objects), without recursion."""
    depth, stack = 0, [(value, 1)]
    while stack:
        item, level = stack.pop()
        if isinstance(item, dict | list):
            depth = max(depth, level)
            if depth > MAX_JSON_DEPTH:
                return depth
            children = item.values() if isinstance(item, dict) else item
            stack.extend((child, level + 1) for child in children)
    return depth


def read_upload(name: str, data: bytes, *, max_bytes: int, max_frames: int) -> SkeletonSequence:
    """Read any format Kinefit reads (found by content, as on the command line), checked."""
    sniff(name, data, max_bytes)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / (name if PLAIN_NAME.fullmatch(name) else "upload")
        path.write_bytes(data)
        try:
            seq = read_sequence(path)
        except (KinefitError, ValueError, UnicodeDecodeError, RecursionError) as exc:
            message = str(exc).replace(str(path), name).replace(folder + "/", "")  # ours
            if "need their Angles file" in message:  # one upload holds one file
                message += " (an upload is one file; `kinefit enroll` and `score` find both)"
            raise HTTPException(422, f"cannot read {message}") from None
    return check_sequence(name, seq, max_frames)
