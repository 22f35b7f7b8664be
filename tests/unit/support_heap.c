/* SPDX-License-Identifier: MIT */
/* support_heap.c - see support_heap.h. Linked into every unit test and
 * bench; it only counts while a caller has asked it to. */
#include <stddef.h>
#include <stdlib.h>

#include "support_heap.h"

/*
 * Count heap calls while `counting` is set. Without ASan, malloc & co are
 * interposed here and forward to glibc's __libc_* entry points; ASan
 * intercepts malloc itself, so under ASan its allocator hooks count.
 */
#if defined(__SANITIZE_ADDRESS__)
#define UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define UNDER_ASAN 1
#endif
#endif

static volatile int counting;
static volatile long heap_calls;

#ifdef UNDER_ASAN
/* from <sanitizer/allocator_interface.h>, which gcc does not install */
int __sanitizer_install_malloc_and_free_hooks(
	void (*malloc_hook)(const volatile void *, size_t),
	void (*free_hook)(const volatile void *));

static void on_malloc(const volatile void *p, size_t n)
{
	(void)p;
	(void)n;
	if (counting)
		heap_calls++;
}

static void on_free(const volatile void *p)
{
	(void)p;
	if (counting)
		heap_calls++;
}

static void heap_hooks(void)
{
	__sanitizer_install_malloc_and_free_hooks(on_malloc, on_free);
}
#else
extern void *__libc_malloc(size_t n);
extern void *__libc_calloc(size_t n, size_t m);
extern void *__libc_realloc(void *p, size_t n);
extern void __libc_free(void *p);

void *malloc(size_t n)
{
	if (counting)
		heap_calls++;
	return __libc_malloc(n);
}

void *calloc(size_t n, size_t m)
{
	if (counting)
		heap_calls++;
	return __libc_calloc(n, m);
}

void *realloc(void *p, size_t n)
{
	if (counting)
		heap_calls++;
	return __libc_realloc(p, n);
}

void free(void *p)
{
	if (counting)
		heap_calls++;
	__libc_free(p);
}

static void heap_hooks(void)
{
}
#endif

void heap_count_begin(void)
{
	heap_hooks();
	heap_calls = 0;
	counting = 1;
}

long heap_count_end(void)
{
	counting = 0;
	return heap_calls;
}
