"""SQLite storage: sessions, their reps, the templates' index and recorded skeletons.

One file in WAL mode (readers never wait for the writer), one connection guarded by a lock
(the web process's request threads and its queue pump share it; every statement is short),
in autocommit: each write is its own transaction, committed when the call returns, with
``synchronous=FULL`` so a committed rep survives a kill of the process and a power cut.
The schema carries a version in ``PRAGMA user_version`` and :data:`MIGRATIONS` brings an
older file up to date on start, so nothing stored is lost across upgrades or restarts.

Template *files* live in the :class:`~pipeline.coach.templates.TemplateLibrary` folder the
coach reads; the ``templates`` table mirrors its index (:meth:`Store.sync_templates`) so the
API can list and join them without touching the folder's JSON.
"""

from __future__ import annotations

import json
import sqlite3
import threading
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

MIGRATIONS = (
    """
    CREATE TABLE sessions (
        id INTEGER PRIMARY KEY,
        started_at REAL NOT NULL,
        ended_at REAL,
        source TEXT NOT NULL          -- the source spec as JSON
    );
    CREATE TABLE reps (
        id INTEGER PRIMARY KEY,
        session_id INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
        number INTEGER NOT NULL,      -- 1, 2, ... within the session (all results)
        at REAL NOT NULL,             -- wall-clock seconds
        exercise TEXT NOT NULL,
        score REAL NOT NULL,
        standard INTEGER NOT NULL,
        result TEXT NOT NULL          -- RepResult.to_json()
    );
    CREATE INDEX reps_session ON reps(session_id);
    CREATE TABLE templates (
        id TEXT PRIMARY KEY,
        exercise TEXT NOT NULL,
        correct INTEGER NOT NULL,
        error TEXT,
        n_frames INTEGER NOT NULL,
        fps REAL NOT NULL,
        source TEXT NOT NULL,
        grp TEXT NOT NULL
    );
    CREATE TABLE recordings (
        id INTEGER PRIMARY KEY,
        created_at REAL NOT NULL,
        fps REAL NOT NULL,
        n_frames INTEGER NOT NULL,
        sequence TEXT NOT NULL        -- kinefit15 skeleton sequence (DESIGN.md's JSON)
    );
    """,
)


# over the judged reps: a live rep that failed only where the camera saw nothing has
# ``judged`` false in its result (reps stored before there was such a field were judged)
MEAN_SCORE = "AVG(CASE WHEN COALESCE(json_extract(r.result, '$.judged'), 1) THEN r.score END)"
SQLITE_INT_MAX = 2**63 - 1  # the largest integer (an id) SQLite holds; beyond: OverflowError


class Store:
    """The app's database; every method is one short transaction."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
        self._db.row_factory = sqlite3.Row
        self._lock = threading.Lock()
        self.templates_version: object = None  # the library's version the mirror is of
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=FULL")
        self._db.execute("PRAGMA foreign_keys=ON")
        self._migrate()

    def _migrate(self) -> None:
        with self._lock:
            version = self._db.execute("PRAGMA user_version").fetchone()[0]
            for number, script in enumerate(MIGRATIONS[version:], start=version + 1):
                self._db.executescript(f"BEGIN; {script}; PRAGMA user_version = {number}; COMMIT;")
            # a session still open was cut short by a crash or a kill: close it where its
            # last rep was (or where it started), so history never shows it running
            self._db.execute(
                "UPDATE sessions SET ended_at = COALESCE("
                "(SELECT MAX(at) FROM reps WHERE session_id = sessions.id), started_at)"
                " WHERE ended_at IS NULL"
            )

    def close(self) -> None:
        with self._lock:
            self._db.close()

    def _query(self, sql: str, args: Iterable[Any] = ()) -> list[sqlite3.Row]:
        with self._lock:
            return self._db.execute(sql, tuple(args)).fetchall()

    def _write(self, sql: str, args: Iterable[Any] = ()) -> int:
        with self._lock:
            return self._db.execute(sql, tuple(args)).lastrowid or 0

    # ---- sessions and reps --------------------------------------------------------
    def start_session(self, source: dict, at: float | None = None) -> int:
        return self._write(
            "INSERT INTO sessions (started_at, source) VALUES (?, ?)",
            (at or time.time(), json.dumps(source)),
        )

    def end_session(self, session_id: int, at: float | None = None) -> None:
        self._write(
            "UPDATE sessions SET ended_at = ? WHERE id = ? AND ended_at IS NULL",
            (at or time.time(), session_id),
        )

    def add_rep(self, session_id: int, result: dict, at: float | None = None) -> tuple[int, int]:
        """Store one rep, numbered on in its session, committed when this returns (a kill
        of the process a moment later loses nothing); returns (row id, number)."""
        with self._lock:
            row = self._db.execute(
                "INSERT INTO reps (session_id, number, at, exercise, score, standard, result)"
                " VALUES (?, (SELECT COUNT(*) + 1 FROM reps WHERE session_id = ?), ?, ?, ?, ?, ?)"
                " RETURNING id, number",
                (
                    session_id,
                    session_id,
                    at or time.time(),
                    result["exercise"],
                    float(result["score"]),
                    int(bool(result["standard"])),
                    json.dumps(result),
                ),
            ).fetchone()
        return row["id"], row["number"]

    def withdraw_rep(self, session_id: int, start_frame: int, end_frame: int) -> bool:
        """Delete the session's rep of these frames (the live coach took it back: it was
        the next rep's set-up) and number the later ones on from it; whether it was there."""
        with self._lock:
            self._db.execute("BEGIN")  # one transaction: the numbers never show a gap
            deleted = self._db.execute(
                "DELETE FROM reps WHERE id = (SELECT id FROM reps WHERE session_id = ?"
                " AND json_extract(result, '$.start_frame') = ?"
                " AND json_extract(result, '$.end_frame') = ? ORDER BY number DESC LIMIT 1)"
                " RETURNING number",
                (session_id, start_frame, end_frame),
            ).fetchall()  # every row: a RETURNING statement still stepping blocks COMMIT
            for (number,) in deleted:
                self._db.execute(
                    "UPDATE reps SET number = number - 1 WHERE session_id = ? AND number > ?",
                    (session_id, number),
                )
            self._db.execute("COMMIT")
        return bool(deleted)

    def sessions(self, limit: int = 100, *, include_empty: bool = False) -> list[dict]:
        """The newest sessions first; without ``include_empty``, not those that ended with
        no rep at all (a source switched away from at once, one of several clicked through,
        a camera that never came): the open session is always listed."""
        kept = "" if include_empty else (
            " WHERE s.ended_at IS NULL OR EXISTS (SELECT 1 FROM reps e WHERE e.session_id = s.id)"
        )  # fmt: skip
        rows = self._query(
            f"SELECT s.*, COUNT(r.id) AS n_reps, {MEAN_SCORE} AS mean_score"
            " FROM sessions s LEFT JOIN reps r ON r.session_id = s.id AND r.exercise != 'unknown'"
            f"{kept} GROUP BY s.id ORDER BY s.id DESC LIMIT ?",
            (limit,),
        )
        return [_session(row) for row in rows]

    def session(self, session_id: int) -> dict | None:
        rows = self._query(
            f"SELECT s.*, COUNT(r.id) AS n_reps, {MEAN_SCORE} AS mean_score"
            " FROM sessions s LEFT JOIN reps r ON r.session_id = s.id AND r.exercise != 'unknown'"
            " WHERE s.id = ? GROUP BY s.id",
            (session_id,),
        )
        return _session(rows[0]) if rows else None

    def reps(self, session_id: int) -> list[dict]:
        rows = self._query(
            "SELECT id, number, at, result FROM reps WHERE session_id = ? ORDER BY number",
            (session_id,),
        )
        return [
            {"id": r["id"], "number": r["number"], "at": r["at"], **json.loads(r["result"])}
            for r in rows
        ]

    # ---- templates' index -----------------------------------------------------------
    def sync_templates(self, templates: Iterable[dict], version: object = None) -> None:
        """Make the ``templates`` table equal to the library's index (the source of truth),
        as of its ``version`` (kept in ``templates_version``)."""
        rows = [
            (
                t["id"],
                t["exercise"],
                int(t["correct"]),
                t["error"],
                t["n_frames"],
                t["fps"],
                t["source"],
                t["group"],
            )
            for t in templates
        ]
        with self._lock:
            self._db.execute("BEGIN")
            self._db.execute("DELETE FROM templates")
            self._db.executemany("INSERT INTO templates VALUES (?, ?, ?, ?, ?, ?, ?, ?)", rows)
            self._db.execute("COMMIT")
            self.templates_version = version

    def templates(self, exercise: str | None = None) -> list[dict]:
        rows = self._query(
            "SELECT * FROM templates WHERE ? IS NULL OR exercise = ? ORDER BY exercise, id",
            (exercise, exercise),
        )
        return [_template(r) for r in rows]

    def template(self, template_id: str) -> dict | None:
        rows = self._query("SELECT * FROM templates WHERE id = ?", (template_id,))
        return _template(rows[0]) if rows else None

    # ---- recorded skeletons -----------------------------------------------------------
    def add_recording(self, sequence: dict) -> int:
        return self._write(
            "INSERT INTO recordings (created_at, fps, n_frames, sequence) VALUES (?, ?, ?, ?)",
            (time.time(), sequence["fps"], len(sequence["frames"]), json.dumps(sequence)),
        )

    def recording(self, recording_id: int) -> dict | None:
        rows = self._query("SELECT sequence FROM recordings WHERE id = ?", (recording_id,))
        return json.loads(rows[0]["sequence"]) if rows else None


def _session(row: sqlite3.Row) -> dict:
    mean = row["mean_score"]
    return {
        "id": row["id"],
        "started_at": row["started_at"],
        "ended_at": row["ended_at"],
        "source": json.loads(row["source"]),
        "n_reps": row["n_reps"],
        "mean_score": None if mean is None else round(mean, 1),
    }


def _template(row: sqlite3.Row) -> dict:
    return {
        "id": row["id"],
        "exercise": row["exercise"],
        "correct": bool(row["correct"]),
        "error": row["error"],
        "n_frames": row["n_frames"],
        "fps": row["fps"],
        "source": row["source"],
        "group": row["grp"],
    }
