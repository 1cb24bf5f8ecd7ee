/// @file
/// A fixed-capacity FIFO for the live analyzer's pairing: the cycles of one side waiting for
/// their partner. Allocated once; no allocation per element.
#pragma once

#include <algorithm>
#include <cstddef>
#include <memory>
#include <type_traits>

namespace hapnet::analysis {

/// A ring of at most capacity() elements of a trivial @p T. Its storage is not touched (not
/// resident) until used, and it starts again at the front whenever it empties or holds only a
/// few elements (Compact()), so that a run reuses the same warm pages instead of walking
/// through the whole capacity, which is for a backlog. No member throws once it is built.
template <typename T>
class FixedFifo {
  static_assert(std::is_trivial_v<T>, "the storage is left uninitialised until used");

 public:
  /// Up to @p capacity elements. @throws std::bad_alloc.
  explicit FixedFifo(std::size_t capacity) : size_(capacity + 1), items_(new T[capacity + 1]) {}
  /// Whether it holds no element.
  bool empty() const noexcept { return head_ == tail_; }
  /// Elements held.
  std::size_t size() const noexcept {
    return head_ >= tail_ ? head_ - tail_ : head_ + size_ - tail_;
  }
  /// Most elements it holds.
  std::size_t capacity() const noexcept { return size_ - 1; }
  /// The oldest element; the FIFO must not be empty.
  const T& front() const noexcept { return items_[tail_]; }
  /// The newest element; the FIFO must not be empty.
  const T& back() const noexcept { return items_[head_ == 0 ? size_ - 1 : head_ - 1]; }
  /// The @p i-th oldest element, i < size().
  const T& operator[](std::size_t i) const noexcept {
    const std::size_t k = tail_ + i;
    return items_[k >= size_ ? k - size_ : k];
  }
  /// A new newest element, for the caller to fill. The caller keeps size() below capacity()
  /// (pop_front() first).
  T& push_back() noexcept {
    T& c = items_[head_];
    head_ = head_ + 1 == size_ ? 0 : head_ + 1;
    return c;
  }
  /// Drops the oldest element; the FIFO must not be empty.
  void pop_front() noexcept {
    tail_ = tail_ + 1 == size_ ? 0 : tail_ + 1;
    if (tail_ == head_) tail_ = head_ = 0;
  }
  /// Moves the elements to the front when they are few (at most kCompactFew) and far from it
  /// (at least kCompactFar in), in order. References to elements are invalid afterwards.
  void Compact() noexcept {
    if (head_ < tail_ || tail_ < kCompactFar || head_ - tail_ > kCompactFew) return;
    std::copy(items_.get() + tail_, items_.get() + head_, items_.get());
    head_ -= tail_;
    tail_ = 0;
  }
  /// The index of the oldest element in the storage (for tests of Compact()).
  std::size_t offset() const noexcept { return tail_; }

  static constexpr std::size_t kCompactFew = 2048;  ///< at most this many are moved
  static constexpr std::size_t kCompactFar = 8192;  ///< from at least this far in

 private:
  std::size_t size_;
  std::unique_ptr<T[]> items_;
  std::size_t head_ = 0, tail_ = 0;
};

}  // namespace hapnet::analysis
