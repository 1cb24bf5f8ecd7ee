// The live analyzer's FIFO of cycles: order, the restart at the front, compaction, wrap-around
// at full capacity, and no allocation after construction.
#include <gtest/gtest.h>

#include <cstdint>
#include <deque>

#include "alloc_counter.hpp"
#include "hapnet/analysis/fifo.hpp"

namespace {

using hapnet::analysis::FixedFifo;

struct Item {
  std::uint64_t id;
  double value;
};

void Push(FixedFifo<Item>& f, std::deque<std::uint64_t>& model, std::uint64_t id) {
  Item& it = f.push_back();
  it.id = id;
  it.value = 0.5 * static_cast<double>(id);
  model.push_back(id);
}

void ExpectSame(const FixedFifo<Item>& f, const std::deque<std::uint64_t>& model) {
  ASSERT_EQ(f.size(), model.size());
  ASSERT_EQ(f.empty(), model.empty());
  for (std::size_t i = 0; i < model.size(); ++i) {
    ASSERT_EQ(f[i].id, model[i]) << "element " << i;
    ASSERT_EQ(f[i].value, 0.5 * static_cast<double>(model[i]));
  }
  if (!model.empty()) {
    EXPECT_EQ(f.front().id, model.front());
    EXPECT_EQ(f.back().id, model.back());
  }
}

TEST(FixedFifo, EmptyingStartsAgainAtTheFront) {
  FixedFifo<Item> f(100);
  std::deque<std::uint64_t> model;
  for (std::uint64_t id = 1; id <= 30; ++id) Push(f, model, id);
  for (int i = 0; i < 29; ++i) {
    f.pop_front();
    model.pop_front();
  }
  EXPECT_EQ(f.offset(), 29u);
  ExpectSame(f, model);
  f.pop_front();
  model.pop_front();
  EXPECT_TRUE(f.empty());
  EXPECT_EQ(f.offset(), 0u);
  Push(f, model, 31);
  ExpectSame(f, model);
}

TEST(FixedFifo, CompactMovesFewElementsFarInToTheFrontInOrder) {
  using F = FixedFifo<Item>;
  F f(100000);
  std::deque<std::uint64_t> model;
  std::uint64_t id = 0;
  // A stream that never empties: one element stays behind, as the slave cycle that brackets
  // the next master cycle does.
  for (std::size_t i = 0; i < F::kCompactFar + 10; ++i) {
    Push(f, model, ++id);
    if (f.size() > 1) {
      f.pop_front();
      model.pop_front();
    }
  }
  ASSERT_GE(f.offset(), F::kCompactFar);
  f.Compact();
  EXPECT_EQ(f.offset(), 0u);
  ExpectSame(f, model);
  // Too many to move: left where they are.
  for (std::size_t i = 0; i < F::kCompactFar + F::kCompactFew + 1; ++i) Push(f, model, ++id);
  for (std::size_t i = 0; i < F::kCompactFar; ++i) {
    f.pop_front();
    model.pop_front();
  }
  const std::size_t at = f.offset();
  f.Compact();
  EXPECT_EQ(f.offset(), at);
  ExpectSame(f, model);
}

TEST(FixedFifo, WrapsAroundAtFullCapacityWithoutAllocating) {
  FixedFifo<Item> f(50);
  std::deque<std::uint64_t> model;
  std::uint64_t id = 0;
  for (int round = 0; round < 7; ++round) {
    while (f.size() < f.capacity()) Push(f, model, ++id);
    for (int i = 0; i < 17; ++i) {  // never empty, so the ring wraps
      f.pop_front();
      model.pop_front();
    }
    f.Compact();  // wrapped or near the front: nothing to do
    ExpectSame(f, model);
  }
  // The same without the model (a deque allocates): the FIFO itself never does.
  const auto before = hapnet::test::AllocationCount();
  for (int round = 0; round < 1000; ++round) {
    while (f.size() < f.capacity()) f.push_back().id = ++id;
    for (int i = 0; i < 17; ++i) f.pop_front();
    f.Compact();
  }
  while (!f.empty()) f.pop_front();
  EXPECT_EQ(hapnet::test::AllocationCount() - before, 0u);
  EXPECT_EQ(f.offset(), 0u);
}

}  // namespace
