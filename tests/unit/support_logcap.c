/* SPDX-License-Identifier: MIT */
/*
 * support_logcap.c - capture what log.c writes (support_logcap.h).
 */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>

#include "bucketd/log.h"
#include "support_logcap.h"

static char *buf;
static size_t len;
static FILE *mem;

int logcap_begin(int level)
{
	buf = NULL;
	len = 0;
	mem = open_memstream(&buf, &len);
	if (!mem)
		return -1;
	log_set_stream(mem);
	log_set_level(level);
	return 0;
}

const char *logcap_text(void)
{
	if (!mem)
		return "";
	fflush(mem);
	return buf ? buf : "";
}

void logcap_end(void)
{
	log_set_stream(NULL);
	if (mem)
		fclose(mem);
	mem = NULL;
	free(buf);
	buf = NULL;
}
