/* SPDX-License-Identifier: MIT */
/*
 * support_logcap.h - capture what log.c writes, for tests that check the
 * daemon's log lines.
 *
 *   logcap_begin(BKD_LOG_INFO);   (a cmocka setup; -1 if it cannot)
 *   ... the code under test ...
 *   strstr(logcap_text(), "<4>...")
 *   logcap_end();                 (a cmocka teardown)
 */
#ifndef BUCKETD_SUPPORT_LOGCAP_H
#define BUCKETD_SUPPORT_LOGCAP_H

/* Send the log to memory from now, at the given level; 0 or -1. */
int logcap_begin(int level);

/* Everything logged since logcap_begin(); "" if nothing. */
const char *logcap_text(void);

/* The log back to stderr; the memory freed. */
void logcap_end(void);

#endif
