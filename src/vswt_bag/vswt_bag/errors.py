"""Errors of bag writing and reading (one line: the problem and the fix)."""

from __future__ import annotations

import errno as errno_codes
from pathlib import Path


class BagError(Exception):
    """A bag cannot be written or read; the message names the problem and the fix."""


class BagWriteError(BagError):
    """Writing a bag's file failed mid-recording (disk full, file size limit, I/O error).

    Parameters
    ----------
    path : Path
        The file that could not be written.
    cause : OSError
        The error of the failed write.
    kept_messages : int
        Messages of the complete chunks that stay in the bag.
    ending : {'summary', 'index', 'footer', 'none'}
        How the MCAP file ends after the failure (see the module's "Write failures").
    metadata_written : bool
        True if metadata.yaml was written for the kept messages.

    Attributes
    ----------
    errno, strerror : int, str
        Those of ``cause``.
    footer_written : bool
        True if the file ends with a valid MCAP footer (``ending != 'none'``).
    """

    ENDINGS = {
        'summary': 'finished',
        'index': 'finished with a chunk index only',
        'footer': 'finished without summary',
        'none': 'cut after its last complete chunk, without footer',
    }

    def __init__(self, path: Path, cause: OSError, kept_messages: int, ending: str,
                 metadata_written: bool) -> None:
        self.path = Path(path)
        self.cause = cause
        self.errno = cause.errno
        self.strerror = cause.strerror or str(cause)
        self.kept_messages = kept_messages
        self.ending = ending
        self.footer_written = ending != 'none'
        self.metadata_written = metadata_written
        kept = self.ENDINGS[ending]
        kept += ', with metadata.yaml' if metadata_written else ', without metadata.yaml'
        if self.errno == errno_codes.EFBIG:
            fix = 'raise the file size limit (ulimit -f) or record a shorter run'
        elif self.errno in (errno_codes.ENOSPC, errno_codes.EDQUOT):
            fix = 'free disk space or record to another file system'
        else:
            fix = 'check the disk and record again'
        code = f' (errno {self.errno})' if self.errno is not None else ''
        super().__init__(
            f'cannot write {self.path}: {self.strerror}{code}; the bag keeps the '
            f'{kept_messages} messages written before ({kept}); {fix}'
        )


