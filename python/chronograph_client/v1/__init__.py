"""The gRPC stubs of chronograph.v1, generated from proto/chronograph/v1 by generate_stubs.py
(do not edit the *_pb2*.py files; regenerate them)."""
