/* SPDX-License-Identifier: MIT */
/* errmsg.c - see errmsg.h. */
#include <stdarg.h>
#include <stdio.h>

#include "bucketd/errmsg.h"

int bkd_fail(char *err, size_t errlen, const char *fmt, ...)
{
	va_list ap;

	if (err && errlen) {
		va_start(ap, fmt);
		vsnprintf(err, errlen, fmt, ap);
		va_end(ap);
	}
	return -1;
}
