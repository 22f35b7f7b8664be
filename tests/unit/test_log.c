/* SPDX-License-Identifier: MIT */
/*
 * test_log.c - the shell's logging: syslog priority prefixes for journald,
 * the -v/-q level, and the rate limiter that keeps a repeating condition
 * to one line per window plus a count.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "bucketd/log.h"
#include "support_logcap.h"

static int open_log(void **state)
{
	(void)state;
	return logcap_begin(BKD_LOG_INFO);
}

static int close_log(void **state)
{
	(void)state;
	logcap_end();
	return 0;
}

static void test_prefixes_and_level(void **state)
{
	(void)state;
	log_err("e %d", 1);
	log_warn("w");
	log_notice("n");
	log_info("i");
	log_debug("d");
	assert_string_equal(logcap_text(), "<3>e 1\n<4>w\n<5>n\n<6>i\n");

	log_set_level(BKD_LOG_INFO + 1); /* -v */
	log_debug("d2");
	assert_non_null(strstr(logcap_text(), "<7>d2\n"));

	log_set_level(BKD_LOG_INFO - 10); /* -qqqq...: errors stay */
	assert_int_equal(log_get_level(), BKD_LOG_ERR);
	log_warn("hidden");
	log_err("shown");
	assert_null(strstr(logcap_text(), "hidden"));
	assert_non_null(strstr(logcap_text(), "<3>shown\n"));
}

static void test_ratelimit(void **state)
{
	struct bkd_ratelimit rl;
	uint64_t t;

	(void)state;
	ratelimit_init(&rl, 60000000u); /* one line a minute */
	/* 200 Hz for two minutes and a bit: three lines, not 24000. */
	for (t = 1000000; t < 1000000 + 121000000u; t += 5000)
		log_ratelimited(&rl, t, BKD_LOG_WARNING, "queue full");
	assert_string_equal(logcap_text(), "<4>queue full\n"
				    "<4>queue full (11999 more in the last 60 s)\n"
				    "<4>queue full (11999 more in the last 60 s)\n");
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup_teardown(test_prefixes_and_level, open_log, close_log),
		cmocka_unit_test_setup_teardown(test_ratelimit, open_log, close_log),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
