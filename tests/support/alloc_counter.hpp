#pragma once
/// @file
/// Global operator new/delete replacements that count allocations, for tests that prove a code
/// path does not touch the heap.
#include <cstdint>

namespace hapnet::test {
/// Number of calls to any operator new made by the calling thread since it started.
std::uint64_t AllocationCount() noexcept;
}  // namespace hapnet::test
