"""Files only this user may have made: opened without following links, checked on the open
file. Pure.

A path checked and then opened can be swapped in between (a symlink planted in /tmp, a key
file replaced after its stat); so the file is opened with O_NOFOLLOW and its type, owner and
mode are read from the open descriptor (fstat), and a directory is checked with lstat.
"""
from __future__ import annotations

import os
import stat
from pathlib import Path

from swarm_common.errors import ConfigError


def open_private(path: str | Path, flags: int, what: str, create_mode: int = 0o600,
                 private: bool = True) -> int:
    """A descriptor of the regular file path, opened with flags and O_NOFOLLOW, owned by this
    user and (private) closed to group and others; ConfigError naming what otherwise."""
    try:
        fd = os.open(path, flags | os.O_NOFOLLOW | os.O_CLOEXEC, create_mode)
    except OSError as exc:
        link = os.path.islink(path)
        raise ConfigError(f"{what} = {str(path)!r}: "
                          + ('a symbolic link; give the file itself' if link else
                             f'cannot read it ({exc.strerror})')) from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ConfigError(f'{what} = {str(path)!r}: not a regular file')
        if st.st_uid != os.geteuid():
            raise ConfigError(f'{what} = {str(path)!r}: owned by uid {st.st_uid}, not by this '
                              f'user ({os.geteuid()})')
        if private and st.st_mode & (stat.S_IRWXG | stat.S_IRWXO):
            raise ConfigError(f'{what} = {str(path)!r}: open to group or others (mode '
                              f'{stat.S_IMODE(st.st_mode):o}); chmod 600 it')
    except BaseException:
        os.close(fd)
        raise
    return fd


def private_dir(path: str | Path, what: str) -> Path:
    """The directory path, made 0700 if missing; ConfigError naming what when it is a
    symbolic link, not a directory, not this user's or writable by group or others."""
    p = Path(path)
    try:
        p.mkdir(mode=0o700, parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f'{what} {str(p)!r}: cannot create it ({exc.strerror})') from None
    st = os.lstat(p)
    if stat.S_ISLNK(st.st_mode) or not stat.S_ISDIR(st.st_mode):
        raise ConfigError(f'{what} {str(p)!r}: not a directory (a link or a file); remove it')
    if st.st_uid != os.geteuid():
        raise ConfigError(f'{what} {str(p)!r}: owned by uid {st.st_uid}, not by this user '
                          f'({os.geteuid()}); remove it or set XDG_RUNTIME_DIR')
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        raise ConfigError(f'{what} {str(p)!r}: writable by group or others (mode '
                          f'{stat.S_IMODE(st.st_mode):o}); chmod 700 it')
    return p
