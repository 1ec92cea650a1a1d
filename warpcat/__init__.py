"""warpcat: batched pantograph-catenary interaction simulator."""
