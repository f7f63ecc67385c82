# Generated protobuf/gRPC code and the one proto <-> engine conversion layer
# (added with the service).
