#pragma once
// Process-wide heap settings for the simulation loop: glibc returns freed memory to the kernel
// and serves big blocks (image buffers, point clouds) through mmap, so every frame of a camera
// paid page faults for buffers it had just freed (rendering ran several times slower). Called
// once at start-up by the executable and the benchmarks.
namespace tg {

void configure_heap();

}  // namespace tg
