#pragma once

/// @file
/// The server's metrics snapshot on the wire (GetStats). Prometheus text is
/// the metrics registry's own rendering, not a wire conversion.
///
/// Stateless, thread safe, never throws.

#include "semmap/server/metrics.h"
#include "semmap/v1/mapping_service.pb.h"

namespace semmap::convert {

/// Per-RPC calls, codes and latency histograms (bucket bounds are
/// kLatencyBucketsMs; the last count is +Inf), counters, gauges, and the
/// memory summed over the sessions.
void statsToProto(const server::ServiceStats& stats, v1::Stats* out);

}  // namespace semmap::convert
