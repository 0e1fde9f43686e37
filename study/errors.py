"""The base of the errors that the ``study`` command reports in one line, ``error: ...`` with
exit status 1, instead of a traceback.

Each module keeps its own error (:class:`~study.protocol.files.ProtocolError`,
:class:`~study.store.StoreError`, :class:`~reports.pages.ReportError`, ...), derived from
:class:`StudyError` as well as from the built-in error it is; the command catches the base, and
so needs none of those modules until a command uses them.
"""


class StudyError(Exception):
    """What the ``study`` command was given or found cannot be used (a protocol, a study file, a
    roster, an output folder), or a run cannot go on; the message says which, and why."""
