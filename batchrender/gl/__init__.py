"""Everything that talks to OpenGL: the context (:mod:`.context`), the entry points moderngl
does not wrap (:mod:`.calls`), programs (:mod:`.programs`) and the per-context caches
(:mod:`.resources`)."""
