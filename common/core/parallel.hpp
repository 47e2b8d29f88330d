// Running independent work items on a few threads. Items are taken in index
// order from a shared counter, so a caller that stores item i's result in
// slot i and reduces the slots in index order gets the same answer for any
// thread count (the planner's searches rely on that).
#pragma once

#include <cstddef>
#include <functional>

namespace cobsp {

// Calls body(i) for every i in [0, count) on `threads` threads (the calling
// one among them; 1: all on the caller, in order). `body` must be safe to
// call concurrently for different i. Returns once every call has returned.
void parallel_for(std::size_t count, int threads, const std::function<void(std::size_t)>& body);

// The threads a "use the machine" default means: the hardware's count, at
// least 1.
int hardware_threads();

}  // namespace cobsp
