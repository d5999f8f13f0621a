#include "core/heap.h"

#include <malloc.h>

namespace tg {

void configure_heap() {
  // Keep up to 256 MiB of freed memory, grow the heap in 64 MiB steps, and allocate blocks
  // below 64 MiB from the heap instead of fresh mmap pages.
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  mallopt(M_TOP_PAD, 64 << 20);
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
}

}  // namespace tg
