/* SPDX-License-Identifier: MIT */
/*
 * support_heap.h - count heap calls in tests and benches, to prove that a
 * tracker step allocates nothing.
 *
 *   heap_count_begin();
 *   ... the code under test ...
 *   long calls = heap_count_end();
 */
#ifndef BUCKETD_SUPPORT_HEAP_H
#define BUCKETD_SUPPORT_HEAP_H

/* Zero the count and count malloc, calloc, realloc and free from now. */
void heap_count_begin(void);

/* Stop counting; the calls since heap_count_begin(). */
long heap_count_end(void);

#endif
