// SPDX-License-Identifier: MIT
/*
 * seccomp-run.c - run a program under a seccomp allow-list:
 *
 *   seccomp-run PROGRAM [ARG]...
 *
 * Installs a filter that allows the system calls of allow.txt (compiled in
 * as allow.h by tools/syscalls/check.py) and kills the process on any
 * other, then execs PROGRAM. A bucketd that makes a call it should not
 * dies of SIGSYS, so a test run under this loader fails loudly instead of
 * a reviewer having to read an strace log. The same list is what a
 * systemd unit's SystemCallFilter= would express; this loader checks it
 * where systemd is not PID 1 (this project's build machines).
 */
#define _GNU_SOURCE
#include <errno.h>
#include <linux/audit.h>
#include <linux/filter.h>
#include <linux/seccomp.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <unistd.h>

#if defined(__x86_64__)
#define ARCH AUDIT_ARCH_X86_64
#elif defined(__aarch64__)
#define ARCH AUDIT_ARCH_AARCH64
#else
#error "seccomp-run: add this architecture's AUDIT_ARCH"
#endif

static const long allowed[] = {
#include "allow.h"
};

#define NALLOW (sizeof(allowed) / sizeof(allowed[0]))

int main(int argc, char **argv)
{
	/* arch check, load nr, one compare per call, kill */
	struct sock_filter prog[4 + 2 * NALLOW + 1];
	struct sock_fprog fprog;
	size_t n = 0;

	if (argc < 2) {
		fprintf(stderr, "usage: seccomp-run PROGRAM [ARG]...\n");
		return 2;
	}
	prog[n++] = (struct sock_filter)BPF_STMT(BPF_LD | BPF_W | BPF_ABS,
						  offsetof(struct seccomp_data, arch));
	prog[n++] = (struct sock_filter)BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, ARCH, 1, 0);
	prog[n++] = (struct sock_filter)BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_KILL_PROCESS);
	prog[n++] = (struct sock_filter)BPF_STMT(BPF_LD | BPF_W | BPF_ABS,
						  offsetof(struct seccomp_data, nr));
	for (size_t i = 0; i < NALLOW; i++) {
		prog[n++] = (struct sock_filter)BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K,
							  (unsigned)allowed[i], 0, 1);
		prog[n++] = (struct sock_filter)BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_ALLOW);
	}
	prog[n++] = (struct sock_filter)BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_KILL_PROCESS);

	fprog.len = (unsigned short)n;
	fprog.filter = prog;
	if (prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0)) {
		perror("seccomp-run: PR_SET_NO_NEW_PRIVS");
		return 1;
	}
	if (syscall(SYS_seccomp, SECCOMP_SET_MODE_FILTER, 0, &fprog)) {
		perror("seccomp-run: seccomp");
		return 1;
	}
	execv(argv[1], argv + 1);
	fprintf(stderr, "seccomp-run: %s: %s\n", argv[1], strerror(errno));
	return 127;
}
