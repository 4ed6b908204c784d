// Uninitialised storage for big arrays of trivially copyable T, 2 MiB-aligned and advised as
// transparent huge pages (Linux, THP in "madvise" mode as Debian ships it): first touch then
// costs one page fault per 2 MiB instead of one per 4 KiB. In this VM the 4 KiB faults of a
// 10^6-light tree build's temporaries (~130 MB) took a third of the build.
#pragma once

#include <cstdlib>
#include <memory>
#include <new>
#include <type_traits>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace vslcuts {

template <class T>
class LargeArray {
  static_assert(std::is_trivially_copyable<T>::value, "LargeArray holds plain data");

 public:
  LargeArray() = default;
  explicit LargeArray(size_t n) { reset(n); }
  // Moves leave the source empty (size 0), not a size without storage.
  LargeArray(LargeArray&& o) noexcept : data_(std::move(o.data_)), size_(o.size_) { o.size_ = 0; }
  LargeArray& operator=(LargeArray&& o) noexcept {
    data_ = std::move(o.data_);
    size_ = o.size_;
    o.size_ = 0;
    return *this;
  }
  void reset(size_t n = 0) {
    data_.reset();
    size_ = 0;
    if (n == 0) return;
    constexpr size_t kAlign = size_t(2) << 20;
    size_t bytes = (n * sizeof(T) + kAlign - 1) / kAlign * kAlign;
    void* p = std::aligned_alloc(kAlign, bytes);
    if (!p) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    madvise(p, bytes, MADV_HUGEPAGE);  // advice only: failure leaves ordinary pages
#endif
    data_.reset(static_cast<T*>(p));
    size_ = n;
  }
  T* data() { return data_.get(); }
  const T* data() const { return data_.get(); }
  T& operator[](size_t i) { return data_.get()[i]; }
  const T& operator[](size_t i) const { return data_.get()[i]; }
  size_t size() const { return size_; }

 private:
  struct Free {
    void operator()(T* p) const { std::free(p); }
  };
  std::unique_ptr<T, Free> data_;
  size_t size_ = 0;
};

}  // namespace vslcuts
