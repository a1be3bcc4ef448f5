"""raabb's fronts: the click CLI and the gRPC service. Thin: parse, call raabb, format."""
