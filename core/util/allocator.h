#pragma once

namespace hyperservo {

// Keeps freed memory in the process heap instead of returning it to the
// system: glibc serves every block over 32 MiB with a fresh mmap, so each
// training batch's large tensors would page-fault in anew (docs/performance.md).
// Call once, first thing in main().
void keepFreedMemoryInTheHeap();

}  // namespace hyperservo
