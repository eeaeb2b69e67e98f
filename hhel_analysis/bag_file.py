"""The .mcap file of a BagWriter, held so that a write that fails leaves a bag that can still be
closed, or recovered (hhel_analysis.recover).

rosbags' MCAP writer (rosbags 0.11, `McapWriter`) writes its file through `storage.bio`, a
buffered file it opens itself: messages go into a chunk in memory, and the file gets only whole
chunks (~64 KiB, bag.CHUNK_SIZE, each followed by its message indexes) and, at close, the
summary. A buffered file that failed half-way (no space, a read-only or failing file system)
holds bytes that may or may not reach the disk later. McapFile takes its place: unbuffered
(each write goes to the kernel at once: a chunk with its message indexes in one,
hhel_analysis.mcap_chunk; the summary at close as rosbags writes it, a few calls per record),
so the bytes on disk are known exactly and the file can be cut back to the end of its last
complete chunk. Its own read-write descriptor stays open until the bag is done: on Linux a
removed file stays writable through it, so a bag whose folder was removed is still closed,
then copied into the folder made anew.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path


class McapFile:
    """rosbags' `bio` of one .mcap file: write, tell and close as rosbags calls them, and what a
    failed write needs (cut, removed, copy_to, release)."""

    def __init__(self, path: Path) -> None:
        """Open the existing file `path` read-write, at its end."""
        self.path = Path(path)
        self.descriptor = os.open(self.path, os.O_RDWR | os.O_CLOEXEC)
        self.position = os.lseek(self.descriptor, 0, os.SEEK_END)
        """Bytes in the file [B]: everything written reached the kernel."""

    @classmethod
    def replacing(cls, storage) -> McapFile:
        """Take over the file of rosbags' McapWriter `storage` (its header written so far)."""
        storage.bio.flush()
        file = cls(storage.path)
        storage.bio.close()
        storage.bio = file
        return file

    def write(self, data: bytes | memoryview) -> int:
        """Write all of `data` [B]; OSError if the file system refuses (what was written stays counted)."""
        view = memoryview(data).cast("B")
        size = view.nbytes
        while view:
            written = os.write(self.descriptor, view)
            self.position += written
            view = view[written:]
        return size

    def tell(self) -> int:
        """The end of the file [B]."""
        return self.position

    def close(self) -> None:
        """rosbags is done with the file; the descriptor stays open until release()."""

    def cut(self, position: int) -> None:
        """Drop every byte after `position` [B] (a record a failed write left unfinished), if the
        file system lets us: on a read-only one the file keeps them, and recovery stops there."""
        try:
            os.ftruncate(self.descriptor, position)
            self.position = os.lseek(self.descriptor, position, os.SEEK_SET)
        except OSError:
            pass

    def removed(self) -> bool:
        """The file is no longer at its path (its folder was removed, or it was replaced)."""
        try:
            current = os.stat(self.path)
        except (FileNotFoundError, NotADirectoryError):
            return True
        except OSError:
            return False  # cannot tell (an I/O error): the writes will say
        opened = os.fstat(self.descriptor)
        return opened.st_nlink == 0 or (current.st_dev, current.st_ino) != (opened.st_dev, opened.st_ino)

    def copy_to(self, path: Path) -> None:
        """A new file `path` (it must not exist) with everything this file holds; OSError if not."""
        size = os.fstat(self.descriptor).st_size
        target = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o644)
        try:
            offset = 0
            while offset < size:
                sent = os.sendfile(target, self.descriptor, offset, size - offset)
                if not sent:
                    raise OSError(errno.EIO, "the file shrank while it was copied", str(self.path))
                offset += sent
            os.fsync(target)
        finally:
            os.close(target)

    def release(self) -> None:
        """Close the descriptor (a removed file is gone with it)."""
        os.close(self.descriptor)
