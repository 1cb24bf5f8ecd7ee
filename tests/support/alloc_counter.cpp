#include "alloc_counter.hpp"

#include <cstdlib>
#include <new>

namespace {
// Per thread, so that a test can drive a real-time path on its own thread while DDS threads,
// which may allocate, run beside it.
thread_local std::uint64_t t_allocations = 0;
}  // namespace

namespace hapnet::test {
std::uint64_t AllocationCount() noexcept { return t_allocations; }
}  // namespace hapnet::test

void* operator new(std::size_t size) {
  ++t_allocations;
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
