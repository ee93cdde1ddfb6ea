"""A least-recently-used cache bounded by count and bytes (framebuffers, readback buffers)."""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

V = TypeVar("V")


class LruCache(Generic[V]):
    """Entries by key, least recently used first out, bounded by ``count`` entries and
    ``nbytes`` bytes (each entry's size given when it is put); the entry just put is always
    kept, however large. ``release`` is called on every entry that leaves."""

    def __init__(self, count: int, nbytes: int, release: Callable[[V], None]) -> None:
        self.count, self.nbytes, self._release = count, nbytes, release
        self._entries: OrderedDict[Hashable, tuple[V, int]] = OrderedDict()
        self.bytes = 0  #: the entries' total size

    def get(self, key: Hashable) -> V | None:
        hit = self._entries.get(key)
        if hit is None:
            return None
        self._entries.move_to_end(key)
        return hit[0]

    def put(self, key: Hashable, value: V, size: int) -> V:
        self.pop(key)
        self._entries[key] = (value, size)
        self.bytes += size
        while len(self._entries) > 1 and (len(self._entries) > self.count
                                          or self.bytes > self.nbytes):
            self.pop(next(iter(self._entries)))
        return value

    def pop(self, key: Hashable) -> None:
        hit = self._entries.pop(key, None)
        if hit is not None:
            self.bytes -= hit[1]
            self._release(hit[0])

    def clear(self) -> None:
        while self._entries:
            self.pop(next(iter(self._entries)))

    def __len__(self) -> int:
        return len(self._entries)

    def keys(self) -> list[Hashable]:
        """Least recently used first."""
        return list(self._entries)
