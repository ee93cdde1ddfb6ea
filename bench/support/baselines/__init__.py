"""Frozen copies of earlier batchrender code, kept verbatim as what a benchmark measures
today's code against. Not maintained: they change only when the comparison is retired."""
