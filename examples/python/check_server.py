"""Checks a live server as a generic client would: server reflection (the grpcio-reflection
client, as grpcurl uses it) lists every service, and grpc.health.v1 answers SERVING."""

import sys

from grpc_health.v1 import health_pb2, health_pb2_grpc
from grpc_reflection.v1alpha.proto_reflection_descriptor_database import ProtoReflectionDescriptorDatabase

from chronograph_client import channel

EXPECTED = {"chronograph.v1.BenchmarkService", "chronograph.v1.SubmissionService",
            "chronograph.v1.LeaderboardService", "chronograph.v1.RewardService", "grpc.health.v1.Health"}


def main():
    ch = channel()
    services = set(ProtoReflectionDescriptorDatabase(ch).get_services())
    missing = EXPECTED - services
    if missing:
        sys.exit(f"reflection does not list {sorted(missing)} (it lists {sorted(services)})")
    status = health_pb2_grpc.HealthStub(ch).Check(health_pb2.HealthCheckRequest(service="")).status
    if status != health_pb2.HealthCheckResponse.SERVING:
        sys.exit(f"health says {status}")
    print("reflection lists:", ", ".join(sorted(services)))
    print("health: SERVING")


if __name__ == "__main__":
    main()
