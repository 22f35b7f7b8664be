/* SPDX-License-Identifier: MIT */
/*
 * errmsg.h - the core's one way of reporting an error: a message into the
 * caller's buffer (char *err, size_t errlen; either may be NULL / 0).
 */
#ifndef BUCKETD_ERRMSG_H
#define BUCKETD_ERRMSG_H

#include <stddef.h>

/* Format the message into err and return -1, so that a parser can say
 * `return bkd_fail(err, errlen, "line %d: ...", n);`. */
int bkd_fail(char *err, size_t errlen, const char *fmt, ...)
	__attribute__((format(printf, 3, 4)));

#endif
