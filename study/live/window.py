"""The participant's window: the task's view, a status bar, and the screens of the protocol.

Layout: the task draws itself (``task.draw``) on the window above a status bar of
:data:`STATUS_HEIGHT` pixels. The bar shows the stage, the condition (and its place in the
participant's order), the run and episode, the task time of the episode, and on its right the
last feedback, one box per action dimension, headed by the dimension's name (the task's
``action_names``): an arrow to the right for +1 and to the left for −1 (corrections; operation
shows the keys held), a green "good" or red "bad" for an evaluation; feedback fades after
:data:`FEEDBACK_SHOWN` seconds.

Screens: text written in the protocol (lines starting ``#`` are headings, rendered larger;
other lines are wrapped to the window's width; a blank line separates paragraphs) with a footer
such as "press SPACE to start the episode", and an overlay for pause and confirmation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pygame

from tasks.base import action_names, feedback_dim, feedback_names

STATUS_HEIGHT = 44  # px
FEEDBACK_SHOWN = 0.6  # s an arrow stays after a correction or evaluation
BACKGROUND = (250, 250, 250)
INK = (20, 20, 20)
MUTED = (110, 110, 110)
BAR = (232, 232, 236)
PLUS = (30, 140, 60)
MINUS = (200, 50, 40)
MARGIN = 28  # px around screen text


@dataclass
class Status:
    """What the status bar shows."""

    stage: str = ""
    condition: str = ""
    position: str = ""  # "2/3": the condition's place in the participant's order
    run: str = ""
    episode: str = ""
    seconds: float = 0.0  # task time of the episode

    def text(self) -> str:
        parts = [self.stage, f"{self.condition} ({self.position})" if self.position else self.condition,
                 f"run {self.run}" if self.run else "", f"episode {self.episode}" if self.episode else "",
                 f"t = {self.seconds:5.1f} s"]
        return "  ·  ".join(p for p in parts if p)


class FeedbackDisplay:
    """The last feedback per action dimension, with when it was given (session seconds), and the
    dimensions' names (none for an evaluation, which is one value)."""

    def __init__(self, kind: str | None, action_dim: int, names: tuple[str, ...] = ()):
        self.kind = kind
        self.dims = 1 if kind == "evaluation" else action_dim
        self.names = () if kind == "evaluation" else tuple(names)[: self.dims]
        self.value = np.zeros(self.dims)
        self.when = np.full(self.dims, -np.inf)

    @classmethod
    def of(cls, kind: str | None, task) -> FeedbackDisplay:
        """The display of a condition on ``task``: a correction's channels (task-space axes on a
        :class:`~tasks.base.TaskSpaceTask`), else the action dimensions."""
        if kind == "correction":
            return cls(kind, feedback_dim(task), feedback_names(task))
        return cls(kind, task.action_dim, action_names(task))

    def update(self, signal: np.ndarray | None, now: float) -> None:
        if signal is None or self.kind is None:
            return
        values = np.asarray(signal, dtype=float).reshape(-1)[: self.dims]
        if self.kind == "operation":  # the keys held now, shown while held
            self.value[:], self.when[:] = values, now
            return
        given = values != 0
        self.value[given], self.when[given] = values[given], now

    def shown(self, now: float) -> np.ndarray:
        """The values to draw now: 0 where faded."""
        if self.kind == "operation":
            return self.value
        return np.where(now - self.when <= FEEDBACK_SHOWN, self.value, 0.0)


class ParticipantWindow:
    """The pygame window of a live session.

    Parameters
    ----------
    size : (int, int)
        Width and height in pixels (the screen's size when ``fullscreen``).
    fullscreen : bool
    title : str
    """

    def __init__(self, size: tuple[int, int] = (800, 600), fullscreen: bool = False, title: str = "coach-study"):
        pygame.display.init()
        pygame.font.init()
        flags = pygame.FULLSCREEN if fullscreen else 0
        self.surface = pygame.display.set_mode((0, 0) if fullscreen else size, flags)
        pygame.display.set_caption(title)
        width, height = self.surface.get_size()
        self.view = self.surface.subsurface((0, 0, width, height - STATUS_HEIGHT))
        scale = height / 600
        self.fonts = {"h1": pygame.font.Font(None, int(46 * scale)), "h2": pygame.font.Font(None, int(36 * scale)),
                      "body": pygame.font.Font(None, int(28 * scale)), "small": pygame.font.Font(None, 22),
                      "tiny": pygame.font.Font(None, 16)}

    @property
    def size(self) -> tuple[int, int]:
        return self.surface.get_size()

    def close(self) -> None:
        pygame.display.quit()

    # The task and its status bar.

    def show_task(self, task, state: np.ndarray, status: Status, feedback: FeedbackDisplay | None, now: float,
                  note: str = "") -> None:
        """Draw one run's state (shape (n,)) with the status bar, and show the frame."""
        task.draw(self.view, state)
        self._status_bar(status, feedback, now)
        if note:
            self._banner(note)
        pygame.display.flip()

    def _status_bar(self, status: Status, feedback: FeedbackDisplay | None, now: float) -> None:
        width, height = self.size
        bar = pygame.Rect(0, height - STATUS_HEIGHT, width, STATUS_HEIGHT)
        self.surface.fill(BAR, bar)
        text = self.fonts["small"].render(status.text(), True, INK)
        self.surface.blit(text, (10, bar.centery - text.get_height() // 2))
        if feedback is not None and feedback.kind is not None:
            self._feedback(feedback, now, bar)

    def _feedback(self, feedback: FeedbackDisplay, now: float, bar: pygame.Rect) -> None:
        """One box per dimension at the bar's right end, its name at the top (the arrow below)."""
        box = bar.height - 10
        names = [self.fonts["tiny"].render(name, True, MUTED) for name in feedback.names]
        width = max([2 * box if feedback.kind == "evaluation" else box] + [n.get_width() + 8 for n in names])
        head = names[0].get_height() if names else 0
        values = feedback.shown(now)
        for d, value in enumerate(values):
            rect = pygame.Rect(bar.right - (len(values) - d) * (width + 6) - 4, bar.top + 5, width, box)
            pygame.draw.rect(self.surface, (255, 255, 255), rect, border_radius=4)
            pygame.draw.rect(self.surface, MUTED, rect, 1, border_radius=4)
            if d < len(names):
                self.surface.blit(names[d], names[d].get_rect(midtop=(rect.centerx, rect.top + 2)))
            if value == 0:
                continue
            colour = PLUS if value > 0 else MINUS
            if feedback.kind == "evaluation":
                label = self.fonts["small"].render("good" if value > 0 else "bad", True, colour)
                self.surface.blit(label, label.get_rect(center=rect.center))
            else:
                self._arrow(pygame.Rect(rect.left, rect.top + head, rect.width, rect.height - head),
                            1 if value > 0 else -1, colour)

    def _arrow(self, rect: pygame.Rect, sign: int, colour: tuple[int, int, int]) -> None:
        cx, cy, half = rect.centerx, rect.centery, min(rect.width, rect.height * 1.4) * 0.35
        tip, back = cx + sign * half, cx - sign * half
        pygame.draw.line(self.surface, colour, (back, cy), (tip - sign * half * 0.5, cy), 4)
        pygame.draw.polygon(self.surface, colour, [(tip, cy), (tip - sign * half * 0.8, cy - half * 0.6),
                                                   (tip - sign * half * 0.8, cy + half * 0.6)])

    def _banner(self, text: str) -> None:
        """A line of text across the middle of the view, on a translucent band."""
        width, height = self.view.get_size()
        rendered = self.fonts["h2"].render(text, True, INK)
        band = pygame.Surface((width, rendered.get_height() + 24), pygame.SRCALPHA)
        band.fill((226, 230, 240, 235))
        top = height // 2 - band.get_height() // 2
        self.surface.blit(band, (0, top))
        self.surface.blit(rendered, rendered.get_rect(center=(width // 2, top + band.get_height() // 2)))

    # Screens.

    def show_text(self, text: str, footer: str = "") -> None:
        """A screen of protocol text, with a footer line at the bottom."""
        width, height = self.size
        self.surface.fill(BACKGROUND)
        y = MARGIN
        for style, line in layout(text):
            if style == "gap":
                y += self.fonts["body"].get_linesize() // 2
                continue
            font = self.fonts[style]
            for wrapped in wrap(line, font, width - 2 * MARGIN):
                self.surface.blit(font.render(wrapped, True, INK), (MARGIN, y))
                y += font.get_linesize()
            if style != "body":
                y += font.get_linesize() // 3
        if footer:
            rendered = self.fonts["body"].render(footer, True, MUTED)
            self.surface.blit(rendered, rendered.get_rect(midbottom=(width // 2, height - MARGIN)))
        pygame.display.flip()


def layout(text: str) -> list[tuple[str, str]]:
    """Protocol text as (style, line): ``h1`` for ``# ``, ``h2`` for ``## `` and deeper, ``gap`` for a
    blank line, ``body`` for a paragraph (consecutive lines joined).

    >>> layout("# Title\\nfirst line\\nsecond\\n\\nnext")
    [('h1', 'Title'), ('body', 'first line second'), ('gap', ''), ('body', 'next')]
    """
    out: list[tuple[str, str]] = []
    paragraph: list[str] = []

    def flush() -> None:
        if paragraph:
            out.append(("body", " ".join(paragraph)))
            paragraph.clear()

    for raw in text.strip().splitlines():
        line = raw.strip()
        if line.startswith("#"):
            flush()
            level = len(line) - len(line.lstrip("#"))
            out.append(("h1" if level == 1 else "h2", line.lstrip("#").strip()))
        elif not line:
            flush()
            if out and out[-1][0] != "gap":
                out.append(("gap", ""))
        elif line.startswith(("- ", "* ")):
            flush()
            out.append(("body", "• " + line[2:]))
        else:
            paragraph.append(line)
    flush()
    return out


def wrap(text: str, font, width: int) -> list[str]:
    """Break ``text`` into lines no wider than ``width`` pixels (a single long word stays whole)."""
    lines, current = [], ""
    for word in text.split():
        candidate = f"{current} {word}".strip()
        if current and font.size(candidate)[0] > width:
            lines.append(current)
            current = word
        else:
            current = candidate
    return lines + [current] if current else lines or [""]
