#pragma once
/// @file
/// Global replacements of every operator new (plain, array, nothrow, aligned) and of malloc,
/// calloc and realloc that count allocations, for tests that prove a code path does not touch
/// the heap.
#include <cstdint>

namespace hapnet::test {
/// Number of allocations (any operator new, malloc, calloc, realloc) made by the calling thread
/// since it started.
std::uint64_t AllocationCount() noexcept;
/// Whether malloc, calloc and realloc are counted: not under a sanitizer, whose runtime owns them
/// (operator new is counted there too).
bool CountsMalloc() noexcept;
}  // namespace hapnet::test
