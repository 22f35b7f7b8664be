/* SPDX-License-Identifier: MIT */
/*
 * test_notify.c - the sd_notify protocol as bucketd speaks it without
 * libsystemd: $NOTIFY_SOCKET read as a path or an abstract name (and
 * refused when empty, relative or too long), WATCHDOG_USEC/WATCHDOG_PID
 * read as sd_watchdog_enabled(3) reads them, the exact datagrams a
 * service manager receives on a socket this test binds (with our
 * credentials attached, which NotifyAccess=main relies on), and a manager
 * that is missing or stops reading: logged once, never blocking, never
 * fatal.
 */
#define _GNU_SOURCE /* SO_PASSCRED, struct ucred: what systemd checks */
#include <errno.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cmocka.h>

#include "bucketd/log.h"
#include "bucketd/notify.h"
#include "support_logcap.h"

static char dir[64];
static char path[128];

static int setup(void **state)
{
	(void)state;
	if (logcap_begin(BKD_LOG_INFO))
		return -1;
	snprintf(dir, sizeof(dir), "/tmp/bkd-notify.XXXXXX");
	if (!mkdtemp(dir))
		return -1;
	snprintf(path, sizeof(path), "%s/notify.sock", dir);
	unsetenv("NOTIFY_SOCKET");
	unsetenv("WATCHDOG_USEC");
	unsetenv("WATCHDOG_PID");
	return 0;
}

static int teardown(void **state)
{
	(void)state;
	logcap_end();
	unlink(path);
	rmdir(dir);
	unsetenv("NOTIFY_SOCKET");
	unsetenv("WATCHDOG_USEC");
	unsetenv("WATCHDOG_PID");
	return 0;
}

static int count(const char *hay, const char *needle)
{
	int n = 0;

	for (hay = strstr(hay, needle); hay; hay = strstr(hay + 1, needle))
		n++;
	return n;
}

/* The manager's side: a datagram socket bound at addr. */
static int bind_manager(const struct sockaddr_un *sa, socklen_t len)
{
	int one = 1;
	int fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);

	assert_true(fd >= 0);
	assert_int_equal(setsockopt(fd, SOL_SOCKET, SO_PASSCRED, &one, sizeof(one)), 0);
	assert_int_equal(bind(fd, (const struct sockaddr *)sa, len), 0);
	return fd;
}

static int bind_path(const char *p)
{
	struct sockaddr_un sa = { .sun_family = AF_UNIX };

	strcpy(sa.sun_path, p);
	return bind_manager(&sa, (socklen_t)(offsetof(struct sockaddr_un, sun_path) + strlen(p) + 1));
}

/* Next datagram, or "" if none is waiting; checks the sender's pid. */
static const char *next_msg(int fd)
{
	static char msg[BKD_NOTIFY_MSG_MAX + 16];
	char cbuf[CMSG_SPACE(sizeof(struct ucred))];
	struct iovec iov = { .iov_base = msg, .iov_len = sizeof(msg) - 1 };
	struct msghdr mh = { .msg_iov = &iov, .msg_iovlen = 1,
			     .msg_control = cbuf, .msg_controllen = sizeof(cbuf) };
	struct cmsghdr *c;
	bool cred = false;
	ssize_t n = recvmsg(fd, &mh, MSG_DONTWAIT);

	if (n < 0) {
		assert_int_equal(errno, EAGAIN);
		return "";
	}
	msg[n] = '\0';
	for (c = CMSG_FIRSTHDR(&mh); c; c = CMSG_NXTHDR(&mh, c)) {
		if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_CREDENTIALS) {
			struct ucred uc;

			memcpy(&uc, CMSG_DATA(c), sizeof(uc));
			assert_int_equal(uc.pid, getpid());
			cred = true;
		}
	}
	assert_true(cred);
	return msg;
}

static void test_address_forms(void **state)
{
	struct sockaddr_un sa;
	socklen_t len = 0;
	const char *why = NULL;
	const size_t base = offsetof(struct sockaddr_un, sun_path);

	(void)state;
	assert_int_equal(notify_parse_address("/run/systemd/notify", &sa, &len, &why), 0);
	assert_int_equal(sa.sun_family, AF_UNIX);
	assert_string_equal(sa.sun_path, "/run/systemd/notify");
	assert_int_equal(len, base + strlen("/run/systemd/notify") + 1);

	/* Abstract: leading NUL, the name after it, no terminator counted. */
	assert_int_equal(notify_parse_address("@/org/freedesktop/systemd1/notify", &sa, &len, &why), 0);
	assert_int_equal(sa.sun_path[0], '\0');
	assert_memory_equal(sa.sun_path + 1, "/org/freedesktop/systemd1/notify", 32);
	assert_int_equal(len, base + 1 + 32);
}

static void test_address_refused(void **state)
{
	struct sockaddr_un sa;
	socklen_t len = 0;
	const char *why = NULL;
	char s[sizeof(sa.sun_path) + 8];

	(void)state;
	assert_int_equal(notify_parse_address(NULL, &sa, &len, &why), -1);
	assert_int_equal(notify_parse_address("", &sa, &len, &why), -1);
	assert_string_equal(why, "empty");
	assert_int_equal(notify_parse_address("@", &sa, &len, &why), -1);
	assert_int_equal(notify_parse_address("run/notify", &sa, &len, &why), -1);
	assert_string_equal(why, "neither an absolute path nor an @abstract name");
	assert_int_equal(notify_parse_address("vsock:2:1234", &sa, &len, &why), -1);

	/* A path needs its terminator in sun_path: 107 characters fit. */
	memset(s, 'a', sizeof(s));
	s[0] = '/';
	s[sizeof(sa.sun_path) - 1] = '\0';
	assert_int_equal(notify_parse_address(s, &sa, &len, &why), 0);
	s[sizeof(sa.sun_path) - 1] = 'a';
	s[sizeof(sa.sun_path)] = '\0';
	why = NULL;
	assert_int_equal(notify_parse_address(s, &sa, &len, &why), -1);
	assert_string_equal(why, "too long for a socket address");

	/* An abstract name has no terminator: '@' + 107 bytes fit, 108 not. */
	s[0] = '@';
	assert_int_equal(notify_parse_address(s, &sa, &len, &why), 0);
	assert_int_equal(len, sizeof(struct sockaddr_un));
	s[sizeof(sa.sun_path)] = 'a';
	s[sizeof(sa.sun_path) + 1] = '\0';
	assert_int_equal(notify_parse_address(s, &sa, &len, &why), -1);
}

static void test_watchdog_values(void **state)
{
	uint64_t u = 0;

	(void)state;
	assert_int_equal(notify_parse_watchdog(NULL, NULL, 42, &u), 0);
	assert_int_equal(notify_parse_watchdog("2000000", NULL, 42, &u), 1);
	assert_int_equal(u, 2000000);
	u = 0;
	assert_int_equal(notify_parse_watchdog("2000000", "42", 42, &u), 1);
	assert_int_equal(u, 2000000);
	/* Meant for the process that exec'd us, not for us: off, no error. */
	u = 7;
	assert_int_equal(notify_parse_watchdog("2000000", "41", 42, &u), 0);
	assert_int_equal(u, 7);
	assert_int_equal(notify_parse_watchdog("18446744073709551614", NULL, 42, &u), 1);
	assert_true(u == UINT64_MAX - 1);

	assert_int_equal(notify_parse_watchdog("", NULL, 42, &u), -1);
	assert_int_equal(notify_parse_watchdog("0", NULL, 42, &u), -1);
	assert_int_equal(notify_parse_watchdog("-1", NULL, 42, &u), -1);
	assert_int_equal(notify_parse_watchdog(" 5", NULL, 42, &u), -1);
	assert_int_equal(notify_parse_watchdog("5s", NULL, 42, &u), -1);
	assert_int_equal(notify_parse_watchdog("18446744073709551615", NULL, 42, &u), -1);
	assert_int_equal(notify_parse_watchdog("99999999999999999999", NULL, 42, &u), -1);
	assert_int_equal(notify_parse_watchdog("1000", "abc", 42, &u), -1);
	assert_int_equal(notify_parse_watchdog("1000", "0", 42, &u), -1);
	assert_int_equal(notify_parse_watchdog("1000", "", 42, &u), -1);
	assert_int_equal(notify_parse_watchdog("1000", "4294967338", 42, &u), -1);
}

static void test_unset_is_silent_noop(void **state)
{
	struct bkd_notify n;

	(void)state;
	notify_init(&n, 5);
	assert_false(n.active);
	notify_ready(&n, 10, "x");
	notify_status(&n, 20, "x");
	notify_watchdog(&n, 3000000);
	notify_reloading(&n, 30);
	notify_stopping(&n);
	assert_false(notify_status_due(&n, 10000000));
	assert_int_equal(n.send_failures, 0);
	assert_string_equal(logcap_text(), "");
}

static void test_path_socket_messages(void **state)
{
	struct bkd_notify n;
	char pid[16];
	int m;

	(void)state;
	m = bind_path(path);
	snprintf(pid, sizeof(pid), "%d", (int)getpid());
	setenv("NOTIFY_SOCKET", path, 1);
	setenv("WATCHDOG_USEC", "2000000", 1);
	setenv("WATCHDOG_PID", pid, 1);
	notify_init(&n, 1000);
	assert_true(n.active);
	assert_int_equal(n.watchdog_us, 2000000);
	assert_int_equal(n.ping_every_us, 1000000);
	assert_string_equal(logcap_text(), "<6>watchdog: 2.000 s, pinging every 1.000 s\n");
	assert_string_equal(next_msg(m), "");

	notify_ready(&n, 1000, "live on vcan0: sigma 0.600");
	assert_string_equal(next_msg(m), "READY=1\nSTATUS=live on vcan0: sigma 0.600");
	assert_false(notify_status_due(&n, 1000 + BKD_NOTIFY_STATUS_US - 1));
	assert_true(notify_status_due(&n, 1000 + BKD_NOTIFY_STATUS_US));

	/* Half the interval: not before, exactly then, then not again. */
	notify_watchdog(&n, 1000 + 999999);
	assert_string_equal(next_msg(m), "");
	notify_watchdog(&n, 1000 + 1000000);
	assert_string_equal(next_msg(m), "WATCHDOG=1");
	notify_watchdog(&n, 1000 + 1500000);
	assert_string_equal(next_msg(m), "");
	assert_int_equal(n.pings, 1);

	notify_status(&n, 2000000, "ok");
	assert_string_equal(next_msg(m), "STATUS=ok");
	notify_reloading(&n, 123456789);
	assert_string_equal(next_msg(m),
			    "RELOADING=1\nMONOTONIC_USEC=123456789\nSTATUS=reloading configuration");
	notify_reloaded(&n, 123456800, "reloaded");
	assert_string_equal(next_msg(m), "READY=1\nSTATUS=reloaded");
	notify_stopping(&n);
	assert_string_equal(next_msg(m), "STOPPING=1\nSTATUS=stopping");
	assert_false(n.active);
	assert_int_equal(n.fd, -1);
	notify_status(&n, 3000000, "after stop"); /* a no-op, not a crash */
	assert_string_equal(next_msg(m), "");
	assert_int_equal(n.send_failures, 0);
	close(m);
}

static void test_abstract_socket(void **state)
{
	struct sockaddr_un sa = { .sun_family = AF_UNIX };
	struct bkd_notify n;
	char name[64], env[80];
	int m;

	(void)state;
	snprintf(name, sizeof(name), "bucketd-test-notify-%d", (int)getpid());
	memcpy(sa.sun_path + 1, name, strlen(name));
	m = bind_manager(&sa, (socklen_t)(offsetof(struct sockaddr_un, sun_path) + 1 + strlen(name)));
	snprintf(env, sizeof(env), "@%s", name);
	setenv("NOTIFY_SOCKET", env, 1);
	notify_init(&n, 0);
	assert_true(n.active);
	assert_int_equal(n.watchdog_us, 0);
	notify_status(&n, 1, "abstract");
	assert_string_equal(next_msg(m), "STATUS=abstract");
	/* No watchdog in the environment: no pings, however long. */
	notify_watchdog(&n, 100000000);
	assert_string_equal(next_msg(m), "");
	notify_stopping(&n);
	assert_string_equal(next_msg(m), "STOPPING=1\nSTATUS=stopping");
	assert_string_equal(logcap_text(), "");
	close(m);
}

static void test_bad_address_logged_not_fatal(void **state)
{
	struct bkd_notify n;
	char s[200];

	(void)state;
	memset(s, 'a', sizeof(s));
	s[0] = '/';
	s[sizeof(s) - 1] = '\0';
	setenv("NOTIFY_SOCKET", s, 1);
	notify_init(&n, 0);
	assert_false(n.active);
	assert_int_equal(count(logcap_text(), "<4>NOTIFY_SOCKET='/aaa"), 1);
	assert_int_equal(count(logcap_text(), "too long for a socket address; not notifying"), 1);
	notify_ready(&n, 1, "x");
	notify_stopping(&n);
	assert_int_equal(count(logcap_text(), "\n"), 1);

	setenv("NOTIFY_SOCKET", "relative.sock", 1);
	notify_init(&n, 0);
	assert_false(n.active);
	assert_int_equal(count(logcap_text(), "neither an absolute path"), 1);
}

static void test_bad_watchdog_logged(void **state)
{
	struct bkd_notify n;

	(void)state;
	setenv("WATCHDOG_USEC", "2s", 1);
	notify_init(&n, 0);
	assert_int_equal(n.ping_every_us, 0);
	assert_string_equal(logcap_text(),
			    "<4>watchdog: bad WATCHDOG_USEC/WATCHDOG_PID in the environment, ignored\n");

	/* Another process's watchdog: off, and nothing to warn about. */
	setenv("WATCHDOG_USEC", "2000000", 1);
	setenv("WATCHDOG_PID", "1", 1);
	notify_init(&n, 0);
	assert_int_equal(n.ping_every_us, 0);
	assert_int_equal(count(logcap_text(), "\n"), 1);
}

/* Nobody bound at the path: every send fails, one warning for the whole
 * outage, one line when it works again, and a new outage is news. */
static void test_send_failure_logged_once(void **state)
{
	struct bkd_notify n;
	int i, m;

	(void)state;
	setenv("NOTIFY_SOCKET", path, 1);
	setenv("WATCHDOG_USEC", "1000", 1);
	notify_init(&n, 0);
	assert_true(n.active);
	for (i = 1; i <= 10; i++)
		notify_watchdog(&n, (uint64_t)i * 1000);
	assert_int_equal(n.pings, 10);
	assert_int_equal(n.send_failures, 10);
	assert_true(n.failing);
	assert_int_equal(count(logcap_text(), "<4>sd_notify: cannot send to NOTIFY_SOCKET: "), 1);
	assert_int_equal(count(logcap_text(), "\n"), 2); /* the watchdog line and that */

	m = bind_path(path);
	notify_status(&n, 20000, "back");
	assert_string_equal(next_msg(m), "STATUS=back");
	assert_false(n.failing);
	assert_int_equal(count(logcap_text(), "<6>sd_notify: sending again, after 10 messages lost"), 1);

	close(m);
	unlink(path);
	notify_status(&n, 30000, "gone again");
	notify_status(&n, 40000, "still gone");
	assert_int_equal(count(logcap_text(), "<4>sd_notify: cannot send"), 2);
	assert_int_equal(n.send_failures, 12);
	notify_stopping(&n);
}

/* A manager that stops reading fills its queue: sends must fail at once
 * (the loop cannot wait on it), and be logged once. */
static void test_full_queue_never_blocks(void **state)
{
	struct bkd_notify n;
	int i, m;

	(void)state;
	m = bind_path(path);
	setenv("NOTIFY_SOCKET", path, 1);
	notify_init(&n, 0);
	for (i = 0; i < 5000; i++)
		notify_status(&n, (uint64_t)i, "a status line nobody reads");
	assert_true(n.send_failures > 0);
	assert_true(n.send_failures < 5000);
	assert_int_equal(count(logcap_text(), "<4>sd_notify: cannot send"), 1);
	assert_string_equal(next_msg(m), "STATUS=a status line nobody reads");
	notify_stopping(&n);
	close(m);
}

/* A status longer than a message is cut, not dropped or split. */
static void test_long_status_cut(void **state)
{
	struct bkd_notify n;
	char status[BKD_NOTIFY_MSG_MAX * 2];
	const char *got;
	int m;

	(void)state;
	memset(status, 'x', sizeof(status));
	status[sizeof(status) - 1] = '\0';
	m = bind_path(path);
	setenv("NOTIFY_SOCKET", path, 1);
	notify_init(&n, 0);
	notify_ready(&n, 0, status);
	got = next_msg(m);
	assert_int_equal(strlen(got), BKD_NOTIFY_MSG_MAX - 1);
	assert_memory_equal(got, "READY=1\nSTATUS=xxx", 18);
	notify_stopping(&n);
	close(m);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_address_forms),
		cmocka_unit_test(test_address_refused),
		cmocka_unit_test(test_watchdog_values),
		cmocka_unit_test_setup_teardown(test_unset_is_silent_noop, setup, teardown),
		cmocka_unit_test_setup_teardown(test_path_socket_messages, setup, teardown),
		cmocka_unit_test_setup_teardown(test_abstract_socket, setup, teardown),
		cmocka_unit_test_setup_teardown(test_bad_address_logged_not_fatal, setup, teardown),
		cmocka_unit_test_setup_teardown(test_bad_watchdog_logged, setup, teardown),
		cmocka_unit_test_setup_teardown(test_send_failure_logged_once, setup, teardown),
		cmocka_unit_test_setup_teardown(test_full_queue_never_blocks, setup, teardown),
		cmocka_unit_test_setup_teardown(test_long_status_cut, setup, teardown),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
