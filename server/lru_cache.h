// A thread-safe LRU cache bounded in bytes: string keys, shared immutable values. An entry
// larger than the whole budget is not stored. Capacity 0 disables the cache.
#pragma once

#include <algorithm>
#include <cstddef>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <utility>

namespace pdeface::server {

template <typename V>
class LruCache {
 public:
  explicit LruCache(size_t capacity_bytes) : capacity_(capacity_bytes) {}

  // The value, marked most recently used, or nullptr.
  std::shared_ptr<const V> get(const std::string& key) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = map_.find(key);
    if (it == map_.end()) return nullptr;
    order_.splice(order_.begin(), order_, it->second);
    return it->second->value;
  }

  // Stores `value` costing `bytes` (key bytes are added), evicting least recently used
  // entries until the total fits. Replaces an existing entry with the same key.
  void put(const std::string& key, std::shared_ptr<const V> value, size_t bytes) {
    const size_t cost = bytes + key.size();
    std::lock_guard<std::mutex> lock(mutex_);
    if (auto it = map_.find(key); it != map_.end()) {
      used_ -= it->second->bytes;
      order_.erase(it->second);
      map_.erase(it);
    }
    if (cost > capacity_ - reserved_) return;
    evict_to(capacity_ - reserved_ - cost);
    order_.push_front(Entry{key, std::move(value), cost});
    map_[key] = order_.begin();
    used_ += cost;
  }

  // Sets `bytes` of the budget aside for something else (a reload's second generation of
  // models), evicting entries to make room; false when the budget is smaller than that.
  bool reserve(size_t bytes) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (bytes > capacity_ - reserved_) return false;
    reserved_ += bytes;
    evict_to(capacity_ - reserved_);
    return true;
  }
  void unreserve(size_t bytes) {
    std::lock_guard<std::mutex> lock(mutex_);
    reserved_ -= std::min(bytes, reserved_);
  }

  size_t capacity_bytes() const { return capacity_; }
  size_t used_bytes() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return used_;
  }
  size_t size() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return map_.size();
  }
  size_t evictions() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return evictions_;
  }

 private:
  struct Entry {
    std::string key;
    std::shared_ptr<const V> value;
    size_t bytes;
  };
  // Evicts least recently used entries until at most `target` bytes are used (under the lock).
  void evict_to(size_t target) {
    while (used_ > target && !order_.empty()) {
      used_ -= order_.back().bytes;
      map_.erase(order_.back().key);
      order_.pop_back();
      ++evictions_;
    }
  }

  const size_t capacity_;
  size_t reserved_ = 0;
  mutable std::mutex mutex_;
  std::list<Entry> order_;  // most recently used first
  std::unordered_map<std::string, typename std::list<Entry>::iterator> map_;
  size_t used_ = 0;
  size_t evictions_ = 0;
};

}  // namespace pdeface::server
