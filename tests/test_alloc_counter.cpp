// The allocation counter that the zero-allocation tests rely on counts every way to allocate:
// a path that allocated by aligned or nothrow new, or by malloc, would otherwise pass them.
#include <gtest/gtest.h>

#include <cstdlib>
#include <new>
#include <vector>

#include "alloc_counter.hpp"

namespace {

// Through a volatile sink, so that the compiler cannot pair and drop an allocation with its
// release (it may, for new-expressions and malloc alike).
void* volatile g_sink = nullptr;

template <class F>
std::uint64_t Allocations(F&& f) {
  const std::uint64_t before = hapnet::test::AllocationCount();
  f();
  return hapnet::test::AllocationCount() - before;
}

}  // namespace

TEST(AllocationCounter, CountsEveryOperatorNew) {
  EXPECT_EQ(Allocations([] {
              g_sink = ::operator new(24);
              ::operator delete(g_sink);
            }),
            1u);
  EXPECT_EQ(Allocations([] {
              g_sink = ::operator new[](24);
              ::operator delete[](g_sink);
            }),
            1u);
  EXPECT_EQ(Allocations([] {
              g_sink = ::operator new(24, std::nothrow);
              ::operator delete(g_sink, std::nothrow);
            }),
            1u);
  EXPECT_EQ(Allocations([] {
              g_sink = ::operator new[](24, std::nothrow);
              ::operator delete[](g_sink, std::nothrow);
            }),
            1u);
  EXPECT_EQ(Allocations([] {
              g_sink = ::operator new (24, std::align_val_t{64});
              EXPECT_EQ(reinterpret_cast<std::uintptr_t>(g_sink) % 64, 0u);
              ::operator delete (g_sink, std::align_val_t{64});
            }),
            1u);
  EXPECT_EQ(Allocations([] {
              g_sink = ::operator new[](24, std::align_val_t{64});
              ::operator delete[](g_sink, std::align_val_t{64});
            }),
            1u);
  EXPECT_EQ(Allocations([] {
              g_sink = ::operator new (24, std::align_val_t{128}, std::nothrow);
              ::operator delete (g_sink, std::align_val_t{128});
            }),
            1u);
  // What containers do: at least one.
  EXPECT_GE(Allocations([] {
              std::vector<double> v(100, 1.0);
              g_sink = v.data();
            }),
            1u);
}

TEST(AllocationCounter, CountsMallocCallocAndRealloc) {
  if (!hapnet::test::CountsMalloc()) {
    GTEST_SKIP() << "under a sanitizer its runtime owns malloc; only operator new is counted";
  }
  EXPECT_EQ(Allocations([] {
              g_sink = std::malloc(24);
              std::free(g_sink);
            }),
            1u);
  EXPECT_EQ(Allocations([] {
              g_sink = std::calloc(3, 8);
              std::free(g_sink);
            }),
            1u);
  EXPECT_EQ(Allocations([] {
              g_sink = std::realloc(nullptr, 24);
              g_sink = std::realloc(g_sink, 4096);
              std::free(g_sink);
            }),
            2u);
}

TEST(AllocationCounter, CountsNothingForWorkOnTheStack) {
  static volatile double sum = 0.0;
  EXPECT_EQ(Allocations([] {
              double x[16] = {};
              for (int i = 0; i < 16; ++i) x[i] = i * 0.5;
              for (double v : x) sum = sum + v;
            }),
            0u);
}
