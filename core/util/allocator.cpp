#include "util/allocator.h"

#include <cstdlib>  // defines __GLIBC__ on glibc

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace hyperservo {

void keepFreedMemoryInTheHeap() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_MAX, 0);              // large blocks come from the heap too
  mallopt(M_TRIM_THRESHOLD, 1 << 30);  // and stay there when freed (up to 1 GiB of free top)
#endif
}

}  // namespace hyperservo
