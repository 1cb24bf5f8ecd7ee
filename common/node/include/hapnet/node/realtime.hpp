#pragma once
/// @file
/// The real-time primitives of the nodes (hapnet::rt), named in hapnet::node where the node's
/// code uses them.

#include "hapnet/latency/histogram.hpp"
#include "hapnet/link/spsc_queue.hpp"
#include "hapnet/rt/realtime.hpp"

namespace hapnet::node {

using latency::LatencyHistogram;
using link::SpscQueue;
using rt::ApplyRealtime;
using rt::ApplyRealtimeToThreads;
using rt::CpuLatencyRequest;
using rt::CycloneSamplePathThreads;
using rt::LoopTimer;
using rt::MonotonicNs;
using rt::NiceThreads;
using rt::RealtimeConfig;
using rt::RealtimeNs;

}  // namespace hapnet::node
