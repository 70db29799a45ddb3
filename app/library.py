"""The template library as the app uses it: a damaged file is skipped with a warning.

:class:`~pipeline.coach.templates.TemplateLibrary` raises on a template file it cannot read
(when the coach first reads it) and on an index it cannot parse. In a running server either
would stop every rep from being scored, so here each template's file is read once whenever
the index changes and those that fail are left out of every listing (the coach, the ghost,
the API and the store's mirror never see them). A corrupt index keeps the last good list
(none at start) and refuses writes, which would otherwise replace the index the user may
still repair. ``problems`` says what was skipped and why (``/api/health``, the dashboard).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable

from pipeline.coach.templates import (
    INDEX,
    NewTemplate,
    Template,
    TemplateError,
    TemplateLibrary,
)
from pipeline.errors import KinefitError

log = logging.getLogger("kinefit")


class GuardedLibrary(TemplateLibrary):
    """A :class:`TemplateLibrary` that skips what it cannot read instead of raising."""

    def __init__(
        self,
        root,
        *,
        create: bool = False,
        auto_refresh: bool = True,
        warn: Callable[[str], None] | None = None,
    ):
        """``warn`` is told each problem once (default: the ``kinefit`` log)."""
        super().__init__(root, create=create, auto_refresh=auto_refresh)
        self._warn = warn or log.warning
        self.skipped: dict[str, str] = {}  # template id → why its file was left out
        self.index_problem: str | None = None
        self._bad_index: int | None = None  # mtime of the corrupt index, not re-read

    def _refresh(self) -> bool:  # under the base's lock: checked before another thread lists
        try:
            mtime = (self.root / INDEX).stat().st_mtime_ns
        except OSError as exc:
            return self._corrupt(None, f"{self.root / INDEX}: {exc.strerror}")
        if mtime == self._bad_index:
            return False
        try:
            changed = super()._refresh()
        except TemplateError as exc:
            return self._corrupt(mtime, str(exc))
        if self.index_problem is not None:
            self._warn(f"template index readable again: {self.root / INDEX}")
        self.index_problem = self._bad_index = None
        if changed:
            self._check_files()
        return changed

    def _corrupt(self, mtime: int | None, problem: str) -> bool:
        if problem != self.index_problem:
            self._warn(f"{problem}; keeping the last good template list")
        self.index_problem, self._bad_index = problem, mtime
        return False

    def _check_files(self) -> None:
        skipped = {}
        for template in super().templates():
            try:
                self.sequence(template)
            except (KinefitError, ValueError, OSError) as exc:
                skipped[template.id] = str(exc)
                if template.id not in self.skipped:
                    self._warn(f"template {template.id} skipped: {exc}")
        self.skipped = skipped

    def templates(self, exercise: str | None = None) -> list[Template]:
        return [t for t in super().templates(exercise) if t.id not in self.skipped]

    @property
    def problems(self) -> list[str]:
        """What is left out and why, as the folder is now (an index repaired or broken
        since the last listing counts: health kept naming one repaired a minute before)."""
        self.refresh()
        index = [self.index_problem] if self.index_problem else []
        return index + [f"template {k} skipped: {v}" for k, v in sorted(self.skipped.items())]

    def _writable(self) -> None:
        self.refresh()
        if self.index_problem is not None:
            raise TemplateError(f"{self.index_problem}: repair or remove it before any change")

    def add_many(self, reps: Iterable[NewTemplate]) -> list[Template]:
        self._writable()
        return super().add_many(reps)

    def remove(self, template_id: str) -> None:
        self._writable()
        super().remove(template_id)
        self.skipped.pop(template_id, None)
