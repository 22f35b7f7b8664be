/* SPDX-License-Identifier: MIT */
/*
 * candump.c - parse and format candump log lines: -l, and -ta as candump
 * prints to a terminal (see candump.h for the forms accepted and written).
 *
 * Hand-written scanning rather than sscanf(): a log is untrusted input, and
 * every refusal must say where and why so replay can report the first bad
 * line; sscanf also accepts signs, spaces and overlong numbers silently.
 */
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <string.h>

#include "bucketd/errmsg.h"
#include "bucketd/candump.h"
#include "bucketd/decimal.h"
#include "bucketd/clock.h"

#define SFF_MASK 0x000007FFu
#define EFF_MASK 0x1FFFFFFFu
#define SEC_DIGITS_MAX 12 /* keeps seconds * 1e6 far inside 64 bits */
#define FRAC_DIGITS_MAX 9
/* candump -ta and -l write seconds since the epoch as 10 digits at least;
 * -td and -tz write 3 (or more past 999 s). */
#define ABS_SEC_DIGITS 10
/* What to do with a log whose lines have no absolute time. */
#define RECORD_HINT "record with candump -l or candump -ta"

static int hexval(char c)
{
	if (c >= '0' && c <= '9')
		return c - '0';
	if (c >= 'A' && c <= 'F')
		return c - 'A' + 10;
	if (c >= 'a' && c <= 'f')
		return c - 'a' + 10;
	return -1;
}

static bool is_space(char c)
{
	return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

/* End of a token: white space or the end of the string. */
static bool at_end(char c)
{
	return c == '\0' || is_space(c);
}

/* The identifier of digits hex digits: 3 (standard, up to 7FF) or 8
 * (extended, or an error frame with CAN_ERR_FLAG); into f. */
static int take_id(uint32_t id, int digits, struct bkd_frame *f, char *err, size_t errlen)
{
	if (digits == 3) {
		if (id > SFF_MASK)
			return bkd_fail(err, errlen, "frame: standard identifier %03X is above 7FF", id);
		f->id = id;
	} else if (digits == 8) {
		if (id & ~(EFF_MASK | BKD_CANDUMP_ERR_FLAG))
			return bkd_fail(err, errlen, "frame: identifier %08X has flag bits other than the error flag", id);
		if (id & BKD_CANDUMP_ERR_FLAG) {
			f->error = true;
			f->id = id & EFF_MASK;
		} else {
			f->extended = true;
			f->id = id;
		}
	} else {
		return bkd_fail(err, errlen, "frame: identifier has %d hex digits, expected 3 or 8", digits);
	}
	return 0;
}

/* The hex identifier at *pp up to the first character that is not a hex
 * digit (which ok_end must accept), into f. */
static int parse_id(const char **pp, bool (*ok_end)(char), const char *want,
		    struct bkd_frame *f, char *err, size_t errlen)
{
	const char *p = *pp;
	uint32_t id = 0;
	int digits = 0, v;

	for (; (v = hexval(*p)) >= 0; p++) {
		if (++digits > 8)
			return bkd_fail(err, errlen, "frame: identifier longer than 8 hex digits");
		id = id << 4 | (uint32_t)v;
	}
	if (!ok_end(*p)) {
		if (at_end(*p))
			return bkd_fail(err, errlen, "frame: no %s after the identifier", want);
		return bkd_fail(err, errlen, "frame: '%c' in the identifier is not a hex digit", *p);
	}
	*pp = p;
	return take_id(id, digits, f, err, errlen);
}

static bool is_hash(char c)
{
	return c == '#';
}

/* A byte's two hex digits at p into *b; false if they are not. */
static bool hex_byte(const char *p, uint8_t *b)
{
	int hi = hexval(p[0]), lo = hi < 0 ? -1 : hexval(p[1]);

	if (lo < 0)
		return false;
	*b = (uint8_t)(hi << 4 | lo);
	return true;
}

/* Keep a data byte: the first 8; a CAN FD frame's others are cut, as the
 * socket module cuts them (struct bkd_frame). */
static void keep_byte(struct bkd_frame *f, uint8_t b)
{
	if (f->len < 8)
		f->data[f->len++] = b;
}

int candump_parse_frame(const char *s, struct bkd_frame *f, char *err, size_t errlen)
{
	const char *p = s;
	unsigned max = 8, n = 0;

	memset(f, 0, sizeof(*f));
	if (parse_id(&p, is_hash, "'#'", f, err, errlen) < 0)
		return -1;
	p++; /* '#' */

	if (*p == '#') {
		/* CAN FD: "##", a hex digit of flags, up to 64 bytes. */
		if (hexval(p[1]) < 0)
			return bkd_fail(err, errlen, "frame: no flags digit after '##'");
		if (f->error)
			return bkd_fail(err, errlen, "frame: an error frame cannot be CAN FD");
		f->fd = true;
		max = 64;
		p += 2;
	} else if (*p == 'R' || *p == 'r') {
		if (f->error)
			return bkd_fail(err, errlen, "frame: an error frame cannot be a remote request");
		f->rtr = true;
		p++;
		if (*p >= '0' && *p <= '8')
			f->len = (uint8_t)(*p++ - '0');
		if (!at_end(*p))
			return bkd_fail(err, errlen, "frame: unexpected '%c' after the remote request", *p);
		return (int)(p - s);
	}

	while (!at_end(*p)) {
		uint8_t b;

		if (*p == '.') {
			p++;
			continue;
		}
		if (*p == '_')
			return bkd_fail(err, errlen, "frame: a raw DLC (_) is not supported");
		if (hexval(*p) < 0)
			return bkd_fail(err, errlen, "frame: '%c' in the data is not a hex digit", *p);
		if (!hex_byte(p, &b))
			return bkd_fail(err, errlen, "frame: odd number of hex digits in the data");
		if (n == max)
			return bkd_fail(err, errlen, "frame: more than %u data bytes", max);
		n++;
		keep_byte(f, b);
		p += 2;
	}
	return (int)(p - s);
}

/*
 * The frame as candump prints it without -l (can-utils'
 * snprintf_long_canframe()): "18FF1081   [8]  CE 72 00 ...",
 * "123   [2]  remote request", CAN FD with a 2-digit length
 * "123  [12]  00 11 ...". Returns the characters consumed, or -1.
 */
static int parse_long_frame(const char *s, struct bkd_frame *f, char *err, size_t errlen)
{
	const char *p = s;
	unsigned len = 0, n = 0, digits = 0;

	memset(f, 0, sizeof(*f));
	if (parse_id(&p, is_space, "length", f, err, errlen) < 0)
		return -1;
	p += strspn(p, " \t");
	if (*p != '[')
		return bkd_fail(err, errlen, "frame: expected '[' and the length after the identifier");
	for (p++; *p >= '0' && *p <= '9' && digits < 3; p++, digits++)
		len = len * 10 + (unsigned)(*p - '0');
	if (digits == 0 || digits > 2 || *p++ != ']')
		return bkd_fail(err, errlen, "frame: expected the length as [8] (CAN) or [64] (CAN FD)");
	if (digits == 2 && f->error)
		return bkd_fail(err, errlen, "frame: an error frame cannot be CAN FD");
	f->fd = digits == 2;
	if (len > (f->fd ? 64u : 8u))
		return bkd_fail(err, errlen, "frame: length %u is above %u", len, f->fd ? 64u : 8u);
	p += strspn(p, " \t");
	if (strncmp(p, "remote request", 14) == 0 && at_end(p[14])) {
		if (f->error || f->fd)
			return bkd_fail(err, errlen, "frame: only a CAN frame can be a remote request");
		f->rtr = true;
		f->len = (uint8_t)len;
		return (int)(p + 14 - s);
	}
	for (; n < len; n++) {
		uint8_t b;

		if (!hex_byte(p, &b) || !at_end(p[2]))
			return bkd_fail(err, errlen, "frame: byte %u of %u is not two hex digits", n + 1, len);
		keep_byte(f, b);
		p += 2;
		p += strspn(p, " \t");
	}
	return (int)(p - s);
}

/* A token of anything but white space at p; its end. */
static const char *skip_token(const char *p)
{
	return p + strcspn(p, " \t\r\n");
}

/* "IFACE ID [": the start of a line candump writes without -t. */
static bool looks_untimed(const char *p)
{
	const char *q = skip_token(p);

	if (q == p || !is_space(*q))
		return false;
	p = q + strspn(q, " \t");
	q = p + strspn(p, "0123456789ABCDEFabcdef");
	if (q == p || !is_space(*q))
		return false;
	q += strspn(q, " \t");
	return *q == '[';
}

/* Parse "(SECONDS.FRACTION)" at *pp into microseconds. */
static int parse_stamp(const char **pp, uint64_t *t_us, int *sec_digits, char *err, size_t errlen)
{
	const char *p = *pp;
	uint64_t sec = 0, usec = 0;
	int n;

	if (*p != '(')
		return bkd_fail(err, errlen, "timestamp: expected '(' at the start of the line");
	p++;
	for (n = 0; *p >= '0' && *p <= '9'; n++, p++) {
		if (n == SEC_DIGITS_MAX)
			return bkd_fail(err, errlen, "timestamp: more than %d digits of seconds", SEC_DIGITS_MAX);
		sec = sec * 10 + (uint64_t)(*p - '0');
	}
	if (n == 0)
		return bkd_fail(err, errlen, "timestamp: no seconds after '('");
	*sec_digits = n;
	if (*p == '-')
		return bkd_fail(err, errlen, "timestamp: a local date and time (candump -tA) has no "
			    "time zone; " RECORD_HINT);
	if (*p != '.')
		return bkd_fail(err, errlen, "timestamp: expected '.' after the seconds");
	p++;
	for (n = 0; *p >= '0' && *p <= '9'; n++, p++) {
		if (n == FRAC_DIGITS_MAX)
			return bkd_fail(err, errlen, "timestamp: more than %d decimals", FRAC_DIGITS_MAX);
		if (n < 6) /* beyond the microsecond: cut */
			usec = usec * 10 + (uint64_t)(*p - '0');
	}
	if (n == 0)
		return bkd_fail(err, errlen, "timestamp: no decimals after '.'");
	for (; n < 6; n++)
		usec *= 10;
	if (*p != ')')
		return bkd_fail(err, errlen, "timestamp: expected ')' after the decimals");
	*t_us = sec * BKD_US_PER_S + usec;
	*pp = p + 1;
	return 0;
}

/* Hex digit values plus one; 0 is not a hex digit. */
static const unsigned char hex_plus1[256] = {
	['0'] = 1, ['1'] = 2, ['2'] = 3, ['3'] = 4, ['4'] = 5, ['5'] = 6, ['6'] = 7,
	['7'] = 8, ['8'] = 9, ['9'] = 10, ['A'] = 11, ['B'] = 12, ['C'] = 13, ['D'] = 14,
	['E'] = 15, ['F'] = 16, ['a'] = 11, ['b'] = 12, ['c'] = 13, ['d'] = 14, ['e'] = 15,
	['f'] = 16,
};

/* Parse n decimal digits at p into *v; false at the first that is not a
 * digit (so the string may end anywhere before p + n). */
static bool fixed_dec(const char *p, int n, uint64_t *v)
{
	uint64_t x = 0;

	for (int i = 0; i < n; i++) {
		unsigned d = (unsigned)(unsigned char)p[i] - '0';

		if (d > 9)
			return false;
		x = x * 10 + d;
	}
	*v = x;
	return true;
}

/*
 * The line as candump -l writes a data frame, and nothing else:
 * "(SSSSSSSSSS.UUUUUU) IFACE XXXXXXXX#HEX" or "... XXX#HEX", at fixed
 * positions up to the interface: 10 digits of seconds, 6 decimals, single
 * spaces; then an 8-digit identifier with no flag bits or a 3-digit one
 * up to 7FF, 0 to 8 data bytes without dots, and "\n", "\r\n" or the end.
 * Fills out as candump_parse_line() would and returns true; false for any
 * other shape, which the general parser then judges (so every refusal
 * keeps its message). Each test stops at the first character that does
 * not fit, so nothing past the string's NUL is read.
 */
static bool parse_fixed(const char *p, struct bkd_candump_line *out)
{
	uint64_t sec, usec;
	uint32_t id = 0;
	int n;

	if (p[0] != '(' || !fixed_dec(p + 1, 10, &sec) || p[11] != '.' ||
	    !fixed_dec(p + 12, 6, &usec) || p[18] != ')' || p[19] != ' ')
		return false;
	p += 20;
	for (n = 0; (unsigned char)*p >= 0x21 && (unsigned char)*p <= 0x7e; n++, p++) {
		if (n == BKD_IFNAME_MAX - 1)
			return false;
		out->ifname[n] = *p;
	}
	if (n == 0 || *p++ != ' ')
		return false;
	for (n = 0; n < 8; n++, p++) {
		unsigned v = hex_plus1[(unsigned char)*p];

		if (!v)
			break;
		id = id << 4 | (v - 1);
	}
	if (*p++ != '#' || (n == 8 ? id > EFF_MASK : n != 3 || id > SFF_MASK))
		return false;
	out->sf.f.extended = n == 8;
	for (n = 0; n < 8; n++, p += 2) {
		unsigned hi = hex_plus1[(unsigned char)p[0]], lo;

		if (!hi)
			break;
		lo = hex_plus1[(unsigned char)p[1]];
		if (!lo)
			return false;
		out->sf.f.data[n] = (uint8_t)((hi - 1) << 4 | (lo - 1));
	}
	if (p[0] == '\r')
		p++;
	if (p[0] == '\n')
		p++;
	if (p[0] != '\0')
		return false;
	out->sf.t_us = sec * BKD_US_PER_S + usec;
	out->sf.f.id = id;
	out->sf.f.len = (uint8_t)n;
	return true;
}

/* The frame after the interface: candump -l's "ID#DATA", or the form of
 * candump -ta ("ID [LEN] ..."), which needs an absolute time (sec_digits). */
static int parse_any_frame(const char *p, int sec_digits, struct bkd_frame *f, char *err,
			   size_t errlen)
{
	const char *end = skip_token(p);

	if (end[strspn(end, " \t")] != '[')
		return candump_parse_frame(p, f, err, errlen);
	if (sec_digits < ABS_SEC_DIGITS)
		return bkd_fail(err, errlen, "timestamp: relative time (candump -td or -tz); " RECORD_HINT);
	return parse_long_frame(p, f, err, errlen);
}

enum bkd_candump_kind candump_parse_line(const char *line, struct bkd_candump_line *out,
					 char *err, size_t errlen)
{
	const char *p = line;
	size_t n = 0;
	int used, sec_digits = 0;

	memset(out, 0, sizeof(*out));
	if (parse_fixed(line, out))
		return BKD_CANDUMP_FRAME;
	memset(out, 0, sizeof(*out));
	while (*p == ' ' || *p == '\t')
		p++;
	if (p[strspn(p, " \t\r\n")] == '\0')
		return BKD_CANDUMP_BLANK;
	if (*p == '#')
		return BKD_CANDUMP_BLANK;
	if (*p != '(' && looks_untimed(p))
		return bkd_fail(err, errlen, "no time stamps (candump without -t); " RECORD_HINT),
		       BKD_CANDUMP_BAD;

	if (parse_stamp(&p, &out->sf.t_us, &sec_digits, err, errlen) < 0)
		return BKD_CANDUMP_BAD;

	if (*p != ' ' && *p != '\t')
		return bkd_fail(err, errlen, "expected a space after the timestamp"), BKD_CANDUMP_BAD;
	while (*p == ' ' || *p == '\t')
		p++;
	while (!at_end(*p)) {
		if ((unsigned char)*p < 0x21 || (unsigned char)*p > 0x7e)
			return bkd_fail(err, errlen, "interface: unprintable character"), BKD_CANDUMP_BAD;
		if (n == BKD_IFNAME_MAX - 1)
			return bkd_fail(err, errlen, "interface: name longer than %d characters",
				    BKD_IFNAME_MAX - 1), BKD_CANDUMP_BAD;
		out->ifname[n++] = *p++;
	}
	if (n == 0)
		return bkd_fail(err, errlen, "interface: missing"), BKD_CANDUMP_BAD;
	if (*p != ' ' && *p != '\t')
		return bkd_fail(err, errlen, "frame: missing after the interface"), BKD_CANDUMP_BAD;
	while (*p == ' ' || *p == '\t')
		p++;

	used = parse_any_frame(p, sec_digits, &out->sf.f, err, errlen);
	if (used < 0)
		return BKD_CANDUMP_BAD;
	p += used;
	p += strspn(p, " \t\r\n");
	/* python-can's writer appends the direction, " R" (received) or
	 * " T" (transmitted); can-utils' readers ignore it, so do we. */
	if ((*p == 'R' || *p == 'T') && at_end(p[1]) && used > 0 && is_space(p[-1]))
		p += 1 + strspn(p + 1, " \t\r\n");
	if (*p != '\0')
		return bkd_fail(err, errlen, "unexpected text after the frame"), BKD_CANDUMP_BAD;
	return BKD_CANDUMP_FRAME;
}

/* Hex and decimal by hand: replay writes a line per output frame, and
 * snprintf() costs several times the rest of the work. */
static const char hex_digits[] = "0123456789ABCDEF";

/* The two hex digits of every byte, byte b at hex_pairs[2 * b]. */
#define HEX_ROW(h) #h "0" #h "1" #h "2" #h "3" #h "4" #h "5" #h "6" #h "7" \
		   #h "8" #h "9" #h "A" #h "B" #h "C" #h "D" #h "E" #h "F"
static const char hex_pairs[] = HEX_ROW(0) HEX_ROW(1) HEX_ROW(2) HEX_ROW(3) HEX_ROW(4)
	HEX_ROW(5) HEX_ROW(6) HEX_ROW(7) HEX_ROW(8) HEX_ROW(9) HEX_ROW(A) HEX_ROW(B)
	HEX_ROW(C) HEX_ROW(D) HEX_ROW(E) HEX_ROW(F);

static size_t put_hex(char *p, uint32_t v, int digits)
{
	for (int i = digits - 1; i >= 0; i--, v >>= 4)
		p[i] = hex_digits[v & 0xF];
	return (size_t)digits;
}

/* An extended identifier's 8 hex digits, a byte's pair at a time. */
static size_t put_hex8(char *p, uint32_t v)
{
	for (int i = 6; i >= 0; i -= 2, v >>= 8)
		memcpy(p + i, hex_pairs + 2 * (v & 0xFF), 2);
	return 8;
}

size_t candump_put_frame(const struct bkd_frame *f, char *p)
{
	size_t n;
	unsigned dlc = f->len > 8 ? 8 : f->len;

	if (f->error)
		n = put_hex8(p, BKD_CANDUMP_ERR_FLAG | (f->id & EFF_MASK));
	else if (f->extended)
		n = put_hex8(p, f->id & EFF_MASK);
	else
		n = put_hex(p, f->id & SFF_MASK, 3);
	p[n++] = '#';
	if (f->fd && !f->error && !f->rtr) {
		p[n++] = '#';
		p[n++] = '0';
	}
	if (f->rtr && !f->error && !f->fd) {
		p[n++] = 'R';
		if (dlc)
			p[n++] = (char)('0' + dlc);
	} else {
		for (unsigned i = 0; i < dlc; i++, n += 2)
			memcpy(p + n, hex_pairs + 2 * f->data[i], 2);
	}
	return n;
}

size_t candump_put_prefix(uint64_t t_us, const char *ifname, char *p)
{
	size_t n = 0, ilen;

	if (!ifname || !ifname[0])
		ifname = "can0";
	ilen = strnlen(ifname, BKD_IFNAME_MAX - 1);
	p[n++] = '(';
	n += bkd_put_dec(p + n, t_us / BKD_US_PER_S, 10);
	p[n++] = '.';
	n += bkd_put_dec(p + n, t_us % BKD_US_PER_S, 6);
	p[n++] = ')';
	p[n++] = ' ';
	memcpy(p + n, ifname, ilen);
	n += ilen;
	p[n++] = ' ';
	return n;
}

/* snprintf semantics for a finished text of n characters. */
static int copy_out(const char *text, size_t n, char *buf, size_t len)
{
	if (len) {
		size_t m = n < len - 1 ? n : len - 1;

		memcpy(buf, text, m);
		buf[m] = '\0';
	}
	return (int)n;
}

int candump_format_frame(const struct bkd_frame *f, char *buf, size_t len)
{
	char tmp[BKD_CANDUMP_FRAME_MAX];

	return copy_out(tmp, candump_put_frame(f, tmp), buf, len);
}

int candump_format_line(const struct bkd_stamped_frame *sf, const char *ifname,
			char *buf, size_t len)
{
	char tmp[BKD_CANDUMP_LINE_MAX];
	size_t n = candump_put_prefix(sf->t_us, ifname, tmp);

	n += candump_put_frame(&sf->f, tmp + n);
	return copy_out(tmp, n, buf, len);
}
