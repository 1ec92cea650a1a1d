"""Device code both integrators share: the structs of a batch, the element laws, lane access,
the recorder, the banded solver and the batched static kernel."""
