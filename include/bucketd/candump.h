/* SPDX-License-Identifier: MIT */
/*
 * candump.h - parse and format lines of the `candump -l` log format, the
 * lingua franca of can-utils, python-can and bucketd's replay mode:
 *
 *   (1700000000.123456) can0 18FF1081#0011223344556677
 *
 * and read the lines candump -ta prints to a terminal:
 *
 *   (1700000000.123456)  can0  18FF1081   [8]  00 11 22 33 44 55 66 77
 *
 * Pure: strings in, strings out; no I/O, no allocation.
 */
#ifndef BUCKETD_CANDUMP_H
#define BUCKETD_CANDUMP_H

#include <stddef.h>
#include <stdint.h>

#include "bucketd/can_frame.h"

#define BKD_IFNAME_MAX 16        /* IFNAMSIZ, NUL included */
#define BKD_CANDUMP_LINE_MAX 80  /* room for any line candump_format_line() writes, NUL included */
#define BKD_CANDUMP_PREFIX_MAX 48 /* room for what candump_put_prefix() writes */
#define BKD_CANDUMP_FRAME_MAX 32  /* room for what candump_put_frame() writes */

/* The error-frame flag of the 8-digit identifier (CAN_ERR_FLAG). */
#define BKD_CANDUMP_ERR_FLAG 0x20000000u

struct bkd_candump_line {
	struct bkd_stamped_frame sf;
	char ifname[BKD_IFNAME_MAX];
};

/* What candump_parse_line() found. */
enum bkd_candump_kind {
	BKD_CANDUMP_BAD = -1,    /* malformed: the reason is in err */
	BKD_CANDUMP_FRAME = 0,   /* a frame, in out */
	BKD_CANDUMP_BLANK = 1,   /* empty, white space only, or a '#' comment */
};

/*
 * Parse the frame part of a line (can-utils' parse_canframe()):
 *   "123#DEADBEEF"              standard id, 3 hex digits, up to 0x7FF
 *   "18FF1081#0011223344556677" extended id, 8 hex digits, up to 0x1FFFFFFF
 *   "18FF1081#00.11.22"         dots between bytes are allowed
 *   "123#"                      no data (len 0)
 *   "123#R", "18FF1081#R8"      remote request, optional length digit 0..8
 *   "20000080#0000000000000000" error frame: CAN_ERR_FLAG in an 8-digit id;
 *                               f->error set, f->id holds the class bits
 *   "123##1AABB"                CAN FD: a flags digit, up to 64 bytes; f->fd
 *                               set, the data cut to 8 as the socket module
 *                               cuts it (the engine refuses and counts it)
 * Refused, with a reason in err: an id of another width, more than 8 data
 * bytes (64 for CAN FD), odd hex digits, anything trailing.
 * s need not be terminated after the frame: parsing stops at the first
 * white space or the end of the string. Returns the number of characters
 * consumed, or -1.
 */
int candump_parse_frame(const char *s, struct bkd_frame *f, char *err, size_t errlen);

/*
 * Parse one line of a candump log (without or with its '\n' / "\r\n"):
 *   -l:  "(1700000000.123456) can0 18FF1081#0011223344556677"
 *   -ta: "(1700000000.123456)  can0  18FF1081   [8]  00 11 22 33 44 55 66 77"
 *        "(1700000000.123456)  can0  123   [2]  remote request"
 *        "(1700000000.123456)  can0  123  [12]  00 11 ... (CAN FD, 2-digit length)"
 *        "(1700000000.123456)  can0  20000004   [8]  00 08 ... (error frame)"
 * The time stamp has seconds, a '.', and 1 to 9 decimals (candump writes 6;
 * beyond the microsecond the decimals are cut). The interface name is 1 to
 * 15 characters. Nothing may follow the frame but white space and, as
 * python-can writes it, a direction " R" or " T" (ignored).
 * candump's forms without absolute time are refused with what to record
 * instead: no time stamp, -td and -tz (seconds of fewer than 10 digits in
 * the -ta form; -ta and -l pad to 10) and -tA (a local date).
 * Returns BKD_CANDUMP_FRAME with out filled, BKD_CANDUMP_BLANK for an empty
 * line or a comment ("# recorded on ..."), or BKD_CANDUMP_BAD with a reason
 * in err such as "timestamp: expected '(' at the start of the line" or
 * "timestamp: relative time (candump -td or -tz); record with candump -l or
 * candump -ta".
 */
enum bkd_candump_kind candump_parse_line(const char *line, struct bkd_candump_line *out,
					 char *err, size_t errlen);

/*
 * Format a frame as candump does (can-utils' snprintf_canframe()):
 *   standard "123#DEADBEEF", extended "18FF20B0#0011223344556677",
 *   remote "123#R" or "123#R4" (length shown when not 0),
 *   error "20000004#0000080000000000" (CAN_ERR_FLAG | class bits),
 *   CAN FD "123##0AABB" (flags not kept: written as 0).
 * Hex digits are upper case. Returns the length (snprintf semantics: the
 * output is truncated to fit buf and always terminated when len > 0).
 */
int candump_format_frame(const struct bkd_frame *f, char *buf, size_t len);

/*
 * Format a whole log line, without the '\n':
 *   "(1700000000.123456) can0 18FF20B0#0011223344556677"
 * Seconds are zero-padded to 10 digits, as candump -l writes them; a NULL
 * or empty ifname is written as "can0", so the line always parses back.
 * Returns the length, with snprintf semantics.
 */
int candump_format_line(const struct bkd_stamped_frame *sf, const char *ifname,
			char *buf, size_t len);

/*
 * The two parts of a line written into p, without a NUL, for a writer
 * that formats one prefix for several frames of the same time:
 * candump_put_prefix() "(1700000000.123456) can0 " (at most
 * BKD_CANDUMP_PREFIX_MAX characters; ifname as in candump_format_line()),
 * candump_put_frame() the frame as candump_format_frame() writes it (at
 * most BKD_CANDUMP_FRAME_MAX). Each returns the number of characters
 * written. Prefix then frame is the line of candump_format_line().
 */
size_t candump_put_prefix(uint64_t t_us, const char *ifname, char *p);
size_t candump_put_frame(const struct bkd_frame *f, char *p);

#endif
