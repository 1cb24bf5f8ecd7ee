#include "alloc_counter.hpp"

#include <cstdlib>
#include <new>

// Under a sanitizer, its runtime owns malloc: only operator new is counted there, on top of it.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define HAPNET_COUNT_MALLOC 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define HAPNET_COUNT_MALLOC 0
#endif
#endif
#ifndef HAPNET_COUNT_MALLOC
#define HAPNET_COUNT_MALLOC 1
#endif

#if HAPNET_COUNT_MALLOC
// glibc's own allocator entry points, under the malloc family counted below.
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t n, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
}
#define HAPNET_RAW_MALLOC __libc_malloc
#else
#define HAPNET_RAW_MALLOC std::malloc
#endif

namespace {
// Per thread, so that a test can drive a real-time path on its own thread while DDS threads,
// which may allocate, run beside it. Static TLS: reading it never allocates.
thread_local std::uint64_t t_allocations = 0;

void* Aligned(std::size_t size, std::align_val_t align) noexcept {
  const std::size_t a = static_cast<std::size_t>(align);
  // aligned_alloc wants a size that is a multiple of the alignment.
  return std::aligned_alloc(a, (size + a - 1) / a * a);
}
}  // namespace

namespace hapnet::test {
std::uint64_t AllocationCount() noexcept { return t_allocations; }
bool CountsMalloc() noexcept { return HAPNET_COUNT_MALLOC != 0; }
}  // namespace hapnet::test

// Every way C and C++ code allocates: plain, array, nothrow and aligned new, and malloc, calloc
// and realloc (aligned_alloc and posix_memalign are not used on the paths under test).
#if HAPNET_COUNT_MALLOC
extern "C" {
void* malloc(std::size_t size) {
  ++t_allocations;
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) {
  ++t_allocations;
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) {
  ++t_allocations;
  return __libc_realloc(p, size);
}
}
#endif

void* operator new(std::size_t size) {
  ++t_allocations;
  if (void* p = HAPNET_RAW_MALLOC(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  ++t_allocations;
  return HAPNET_RAW_MALLOC(size ? size : 1);
}
void* operator new[](std::size_t size, const std::nothrow_t& t) noexcept {
  return operator new(size, t);
}
void* operator new(std::size_t size, std::align_val_t align) {
  ++t_allocations;
  if (void* p = Aligned(size, align)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size, std::align_val_t align) { return operator new(size, align); }
void* operator new(std::size_t size, std::align_val_t align, const std::nothrow_t&) noexcept {
  ++t_allocations;
  return Aligned(size, align);
}
void* operator new[](std::size_t size, std::align_val_t align, const std::nothrow_t& t) noexcept {
  return operator new(size, align, t);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
