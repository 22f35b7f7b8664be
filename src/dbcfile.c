/* SPDX-License-Identifier: MIT */
/*
 * dbcfile.c - see dbcfile.h: a recursive-descent reader for the DBC subset
 * bucketd's inputs need, and the bit extraction of a signal from a frame.
 *
 * The reader walks the text with one cursor that counts lines, so that a
 * string spanning lines (a CM_ comment) keeps the numbering right and
 * every refusal names FILE:LINE. Statements start with their keyword;
 * within a statement, white space including new lines separates tokens,
 * except that an SG_ line's receiver list ends at the end of its line and
 * NS_'s list is the indented lines after it.
 *
 * Pure: no I/O but dbc_load(), no allocation, no globals.
 */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bucketd/dbcfile.h"
#include "bucketd/errmsg.h"

/* Longest number token we accept (digits, sign, point, exponent). */
#define NUM_MAX_LEN 64
/* VFrameFormat values beyond the tables: unset, and a string naming
 * J1939PG or not (BA_ and BA_DEF_DEF_ may give the enum by index or by
 * its name; resolved once BA_DEF_ has been read). */
#define VFF_UNSET (-1)
#define VFF_J1939_NAME (-2)
#define VFF_OTHER_NAME (-3)
/* cur_msg while the signals of VECTOR__INDEPENDENT_SIG_MSG are read. */
#define MSG_NONE (-1)
#define MSG_DROPPED (-2)

static const char INDEPENDENT_MSG[] = "VECTOR__INDEPENDENT_SIG_MSG";

struct cursor {
	const char *p;
	int line;
	const char *file;
	char *err;
	size_t errlen;
	struct bkd_dbc *db;
	int cur_msg;                        /* message SG_ lines belong to */
	int vff_j1939;                      /* index of "J1939PG" in the enum */
	int vff_default;                    /* BA_DEF_DEF_ "VFrameFormat" */
	int vff[BKD_DBC_MAX_MESSAGES];      /* BA_ "VFrameFormat" BO_ id */
	bool dropped_seen;
};

static int fail(struct cursor *c, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static int fail(struct cursor *c, const char *fmt, ...)
{
	char why[BKD_DBC_NAME_MAX * 4];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(why, sizeof(why), fmt, ap);
	va_end(ap);
	return bkd_fail(c->err, c->errlen, "%s:%d: %s", c->file, c->line, why);
}

/* --------------------------------------------------------------- lexing */

static bool is_ident_start(char ch)
{
	return (ch >= 'A' && ch <= 'Z') || (ch >= 'a' && ch <= 'z') || ch == '_';
}

static bool is_ident_char(char ch)
{
	return is_ident_start(ch) || (ch >= '0' && ch <= '9');
}

/* Blanks within a line. */
static void skip_blanks(struct cursor *c)
{
	while (*c->p == ' ' || *c->p == '\t' || *c->p == '\r')
		c->p++;
}

/* Blanks and new lines. */
static void skip_ws(struct cursor *c)
{
	for (;;) {
		skip_blanks(c);
		if (*c->p != '\n')
			return;
		c->p++;
		c->line++;
	}
}

/* Past the end of the current line. */
static void skip_line(struct cursor *c)
{
	while (*c->p && *c->p != '\n')
		c->p++;
	if (*c->p == '\n') {
		c->p++;
		c->line++;
	}
}

static bool at_eol(struct cursor *c)
{
	skip_blanks(c);
	return *c->p == '\n' || *c->p == '\0';
}

static int expect(struct cursor *c, char ch, const char *what)
{
	skip_ws(c);
	if (*c->p != ch)
		return fail(c, "expected '%c' %s", ch, what);
	c->p++;
	return 0;
}

/* A name into buf (size bytes with the NUL); what says what it names. */
static int read_ident(struct cursor *c, char *buf, size_t size, const char *what)
{
	size_t n = 0;

	skip_ws(c);
	if (!is_ident_start(*c->p))
		return fail(c, "expected %s", what);
	while (is_ident_char(c->p[n]))
		n++;
	if (n >= size)
		return fail(c, "%s '%.*s' longer than %zu characters", what, (int)n, c->p, size - 1);
	memcpy(buf, c->p, n);
	buf[n] = '\0';
	c->p += n;
	return 0;
}

/* A decimal number: [+-]digits[.digits][(e|E)[+-]digits], finite. Not
 * strtod() alone: it would take "inf", "nan" and hexadecimal. */
static int read_number(struct cursor *c, double *out, const char *what)
{
	char buf[NUM_MAX_LEN];
	const char *s;
	size_t n = 0;
	bool digits = false;
	char *end;

	skip_ws(c);
	s = c->p;
	if (s[n] == '+' || s[n] == '-')
		n++;
	while (s[n] >= '0' && s[n] <= '9') {
		n++;
		digits = true;
	}
	if (s[n] == '.') {
		n++;
		while (s[n] >= '0' && s[n] <= '9') {
			n++;
			digits = true;
		}
	}
	if (!digits)
		return fail(c, "expected a number for %s", what);
	if (s[n] == 'e' || s[n] == 'E') {
		size_t m = n + 1;

		if (s[m] == '+' || s[m] == '-')
			m++;
		if (!(s[m] >= '0' && s[m] <= '9'))
			return fail(c, "malformed exponent in the number for %s", what);
		while (s[m] >= '0' && s[m] <= '9')
			m++;
		n = m;
	}
	if (is_ident_char(s[n]) || s[n] == '.')
		return fail(c, "malformed number for %s", what);
	if (n >= sizeof(buf))
		return fail(c, "number for %s longer than %zu characters", what, sizeof(buf) - 1);
	memcpy(buf, s, n);
	buf[n] = '\0';
	errno = 0;
	*out = strtod(buf, &end);
	if (!isfinite(*out))
		return fail(c, "number for %s out of range: %s", what, buf);
	c->p += n;
	return 0;
}

/* A decimal integer 0..max. */
static int read_uint(struct cursor *c, uint64_t max, uint64_t *out, const char *what)
{
	uint64_t v = 0;
	size_t n = 0;

	skip_ws(c);
	if (!(c->p[0] >= '0' && c->p[0] <= '9'))
		return fail(c, "expected an unsigned integer for %s", what);
	while (c->p[n] >= '0' && c->p[n] <= '9') {
		unsigned d = (unsigned)(c->p[n] - '0');

		if (v > (max - d) / 10)
			return fail(c, "%s out of range (at most %llu)", what, (unsigned long long)max);
		v = v * 10 + d;
		n++;
	}
	if (is_ident_char(c->p[n]) || c->p[n] == '.')
		return fail(c, "malformed integer for %s", what);
	c->p += n;
	*out = v;
	return 0;
}

/* A quoted string, \" and \\ escaped; it may span lines. buf NULL: skip
 * it. A string longer than size - 1 is refused, or with clip kept to its
 * first size - 1 characters (attribute strings: only short ones are ever
 * compared, and a long one must not refuse the file). */
static int read_quoted(struct cursor *c, char *buf, size_t size, const char *what, bool clip)
{
	size_t n = 0;
	int line0;

	skip_ws(c);
	if (*c->p != '"')
		return fail(c, "expected a quoted string for %s", what);
	line0 = c->line;
	c->p++;
	for (;;) {
		char ch = *c->p;

		if (ch == '\0') {
			c->line = line0;
			return fail(c, "unterminated string for %s", what);
		}
		c->p++;
		if (ch == '"')
			break;
		if (ch == '\\' && (*c->p == '"' || *c->p == '\\'))
			ch = *c->p++;
		if (ch == '\n')
			c->line++;
		if (buf && n + 1 < size)
			buf[n++] = ch;
		else if (buf && !clip)
			return fail(c, "%s longer than %zu characters", what, size - 1);
	}
	if (buf)
		buf[n] = '\0';
	return 0;
}

static int read_string(struct cursor *c, char *buf, size_t size, const char *what)
{
	return read_quoted(c, buf, size, what, false);
}

static int read_clipped(struct cursor *c, char *buf, size_t size, const char *what)
{
	return read_quoted(c, buf, size, what, true);
}

/* A string or a number (an attribute value): a string into buf, or a
 * number into *num with buf set to "". */
static int read_value(struct cursor *c, char *buf, size_t size, double *num)
{
	skip_ws(c);
	*num = 0;
	if (*c->p == '"')
		return read_clipped(c, buf, size, "the attribute value");
	buf[0] = '\0';
	return read_number(c, num, "the attribute value");
}

/* Up to and past the ';' that ends a statement, over strings. */
static int skip_statement(struct cursor *c, const char *kw)
{
	int line0 = c->line;

	for (;;) {
		skip_ws(c);
		if (*c->p == '\0') {
			c->line = line0;
			return fail(c, "%s without its ';'", kw);
		}
		if (*c->p == ';') {
			c->p++;
			return 0;
		}
		if (*c->p == '"') {
			if (read_string(c, NULL, 0, kw) != 0)
				return -1;
		} else {
			c->p++;
		}
	}
}

static int end_statement(struct cursor *c, const char *kw)
{
	skip_ws(c);
	if (*c->p != ';')
		return fail(c, "%s: expected ';'", kw);
	c->p++;
	return 0;
}

/* Nothing else may follow on this line. */
static int end_line(struct cursor *c, const char *kw)
{
	if (!at_eol(c))
		return fail(c, "%s: unexpected '%c'", kw, *c->p);
	return 0;
}

/* ------------------------------------------------------------ the tables */

static int find_message_by_raw_id(const struct bkd_dbc *db, uint64_t raw)
{
	for (size_t i = 0; i < db->n_msg; i++) {
		uint64_t r = db->msg[i].id | (db->msg[i].extended ? BKD_DBC_EXTENDED_FLAG : 0);

		if (r == raw)
			return (int)i;
	}
	return -1;
}

/* Linear bit index of a Motorola start bit: 0 = the most significant bit
 * of byte 0, 8 = that of byte 1 (the DBC numbers bit b of byte k 8k + b,
 * b = 0 the least significant). */
static unsigned motorola_msb(unsigned start)
{
	return (start / 8) * 8 + (7 - start % 8);
}

unsigned dbc_signal_bytes(const struct bkd_dbc_signal *s)
{
	if (s->big_endian)
		return (motorola_msb(s->start) + s->length - 1) / 8 + 1;
	return (s->start + s->length + 7u) / 8;
}

/* ----------------------------------------------------------- statements */

static int parse_bo(struct cursor *c)
{
	struct bkd_dbc *db = c->db;
	struct bkd_dbc_message *m;
	char name[BKD_DBC_NAME_MAX], sender[BKD_DBC_NAME_MAX];
	uint64_t raw, dlc;

	if (read_uint(c, 0xFFFFFFFFu, &raw, "the message identifier") != 0 ||
	    read_ident(c, name, sizeof(name), "a message name") != 0 ||
	    expect(c, ':', "after the message name") != 0 ||
	    read_uint(c, 0xFFFFFFFFu, &dlc, "the message length") != 0 ||
	    read_ident(c, sender, sizeof(sender), "the sending node") != 0 ||
	    end_line(c, "BO_") != 0)
		return -1;
	if (strcmp(name, INDEPENDENT_MSG) == 0) {
		c->cur_msg = MSG_DROPPED;
		return 0;
	}
	if (dlc > 8)
		return fail(c, "message %s: length %llu bytes: CAN FD is not supported (at most 8)",
			    name, (unsigned long long)dlc);
	if ((raw & BKD_DBC_EXTENDED_FLAG) ? (raw & ~(uint64_t)BKD_DBC_EXTENDED_FLAG) > 0x1FFFFFFFu
					   : raw > 0x7FFu)
		return fail(c, "message %s: identifier %llu is neither 11-bit nor a flagged 29-bit one",
			    name, (unsigned long long)raw);
	for (size_t i = 0; i < db->n_msg; i++) {
		if (strcmp(db->msg[i].name, name) == 0)
			return fail(c, "message %s defined twice (line %d)", name, db->msg[i].line);
	}
	if (find_message_by_raw_id(db, raw) >= 0)
		return fail(c, "message %s: identifier %llu already used by %s", name,
			    (unsigned long long)raw, db->msg[find_message_by_raw_id(db, raw)].name);
	if (db->n_msg >= BKD_DBC_MAX_MESSAGES)
		return fail(c, "more than %d messages", BKD_DBC_MAX_MESSAGES);
	m = &db->msg[db->n_msg];
	memset(m, 0, sizeof(*m));
	memcpy(m->name, name, sizeof(name));
	m->extended = (raw & BKD_DBC_EXTENDED_FLAG) != 0;
	m->id = (uint32_t)(raw & 0x1FFFFFFFu);
	m->dlc = (uint8_t)dlc;
	m->first_signal = (uint16_t)db->n_sig;
	m->line = c->line;
	c->cur_msg = (int)db->n_msg++;
	return 0;
}

/* Receivers: names separated by commas, to the end of the line. */
static int parse_receivers(struct cursor *c)
{
	char node[BKD_DBC_NAME_MAX];

	if (at_eol(c))
		return 0;
	for (;;) {
		skip_blanks(c);
		if (!is_ident_start(*c->p))
			return fail(c, "SG_: expected a receiving node");
		if (read_ident(c, node, sizeof(node), "a receiving node") != 0)
			return -1;
		if (at_eol(c))
			return 0;
		if (*c->p != ',')
			return fail(c, "SG_: unexpected '%c' in the receivers", *c->p);
		c->p++;
	}
}

static int parse_sg(struct cursor *c)
{
	struct bkd_dbc *db = c->db;
	struct bkd_dbc_signal s;
	struct bkd_dbc_message *m;
	uint64_t start, length;
	char order, sign;

	memset(&s, 0, sizeof(s));
	s.line = c->line;
	if (c->cur_msg == MSG_NONE)
		return fail(c, "SG_ outside a message (it must follow its BO_)");
	if (read_ident(c, s.name, sizeof(s.name), "a signal name") != 0)
		return -1;
	skip_blanks(c);
	if (*c->p != ':') {
		char mux[BKD_DBC_NAME_MAX];

		if (is_ident_start(*c->p) && read_ident(c, mux, sizeof(mux), "':'") == 0 &&
		    (mux[0] == 'M' || mux[0] == 'm'))
			return fail(c, "signal %s: multiplexed signals (%s) are not supported",
				    s.name, mux);
		return fail(c, "signal %s: expected ':'", s.name);
	}
	c->p++;
	if (read_uint(c, 63, &start, "the start bit") != 0 ||
	    expect(c, '|', "after the start bit") != 0 ||
	    read_uint(c, 64, &length, "the length") != 0 ||
	    expect(c, '@', "after the length") != 0)
		return -1;
	if (length < 1)
		return fail(c, "signal %s: length 0", s.name);
	order = *c->p;
	if (order != '0' && order != '1')
		return fail(c, "signal %s: byte order must be @0 (Motorola) or @1 (Intel)", s.name);
	c->p++;
	sign = *c->p;
	if (sign != '+' && sign != '-')
		return fail(c, "signal %s: expected '+' (unsigned) or '-' (signed) after @%c",
			    s.name, order);
	c->p++;
	if (expect(c, '(', "before the factor") != 0 ||
	    read_number(c, &s.factor, "the factor") != 0 ||
	    expect(c, ',', "after the factor") != 0 ||
	    read_number(c, &s.offset, "the offset") != 0 ||
	    expect(c, ')', "after the offset") != 0 ||
	    expect(c, '[', "before the minimum") != 0 ||
	    read_number(c, &s.minimum, "the minimum") != 0 ||
	    expect(c, '|', "after the minimum") != 0 ||
	    read_number(c, &s.maximum, "the maximum") != 0 ||
	    expect(c, ']', "after the maximum") != 0 ||
	    read_string(c, s.unit, sizeof(s.unit), "the unit") != 0 ||
	    parse_receivers(c) != 0)
		return -1;
	s.start = (uint8_t)start;
	s.length = (uint8_t)length;
	s.big_endian = order == '0';
	s.is_signed = sign == '-';
	if (c->cur_msg == MSG_DROPPED)
		return 0;
	m = &db->msg[c->cur_msg];
	if (s.big_endian ? motorola_msb(s.start) + s.length > 8u * m->dlc
			 : s.start + s.length > 8u * m->dlc)
		return fail(c, "signal %s: %u bits from bit %u (%s) do not fit in %s's %u bytes",
			    s.name, s.length, s.start, s.big_endian ? "Motorola" : "Intel",
			    m->name, m->dlc);
	for (unsigned i = 0; i < m->signal_count; i++) {
		if (strcmp(db->sig[m->first_signal + i].name, s.name) == 0)
			return fail(c, "signal %s defined twice in %s", s.name, m->name);
	}
	if (db->n_sig >= BKD_DBC_MAX_SIGNALS)
		return fail(c, "more than %d signals", BKD_DBC_MAX_SIGNALS);
	s.message = (uint16_t)c->cur_msg;
	db->sig[db->n_sig++] = s;
	m->signal_count++;
	return 0;
}

/* NS_ : the new-symbol list, the indented (or blank) lines after it. */
static int parse_ns(struct cursor *c)
{
	if (expect(c, ':', "after NS_") != 0)
		return -1;
	skip_line(c);
	while (*c->p == ' ' || *c->p == '\t' || *c->p == '\r' || *c->p == '\n')
		skip_line(c);
	return 0;
}

static int parse_bs(struct cursor *c)
{
	if (expect(c, ':', "after BS_") != 0)
		return -1;
	skip_line(c);
	return 0;
}

static int parse_bu(struct cursor *c)
{
	char node[BKD_DBC_NAME_MAX];

	skip_blanks(c);
	if (*c->p != ':')
		return fail(c, "expected ':' after BU_");
	c->p++;
	while (!at_eol(c)) {
		skip_blanks(c);
		if (*c->p == ',') {
			c->p++;
			continue;
		}
		if (read_ident(c, node, sizeof(node), "a node name") != 0)
			return -1;
	}
	return 0;
}

static bool is_vff(const char *name)
{
	return strcmp(name, "VFrameFormat") == 0;
}

/* BA_DEF_ [BU_|BO_|SG_|EV_] "name" TYPE ...; the J1939PG index of
 * VFrameFormat's enum is kept. */
static int parse_ba_def(struct cursor *c)
{
	char name[BKD_DBC_NAME_MAX], kind[BKD_DBC_NAME_MAX], type[BKD_DBC_NAME_MAX];
	char value[BKD_DBC_NAME_MAX];

	kind[0] = '\0';
	skip_ws(c);
	if (*c->p != '"' && read_ident(c, kind, sizeof(kind), "an object type or the attribute name") != 0)
		return -1;
	if (kind[0] && strcmp(kind, "BU_") && strcmp(kind, "BO_") && strcmp(kind, "SG_") &&
	    strcmp(kind, "EV_"))
		return fail(c, "BA_DEF_: unknown object type %s", kind);
	if (read_clipped(c, name, sizeof(name), "the attribute name") != 0 ||
	    read_ident(c, type, sizeof(type), "the attribute type") != 0)
		return -1;
	if (!(is_vff(name) && strcmp(kind, "BO_") == 0 && strcmp(type, "ENUM") == 0))
		return skip_statement(c, "BA_DEF_");
	for (int i = 0;; i++) {
		skip_ws(c);
		if (*c->p == ';') {
			c->p++;
			return 0;
		}
		if (i > 0 && expect(c, ',', "between enum values") != 0)
			return -1;
		if (read_clipped(c, value, sizeof(value), "an enum value") != 0)
			return -1;
		if (strcmp(value, "J1939PG") == 0)
			c->vff_j1939 = i;
	}
}

static int vff_of(const char *str, double num)
{
	if (str[0])
		return strcmp(str, "J1939PG") == 0 ? VFF_J1939_NAME : VFF_OTHER_NAME;
	if (num < 0 || num > BKD_DBC_MAX_MESSAGES * 1000.0 || num != floor(num))
		return VFF_OTHER_NAME;
	return (int)num;
}

static int parse_ba_def_def(struct cursor *c)
{
	char name[BKD_DBC_NAME_MAX], str[BKD_DBC_NAME_MAX * 2];
	double num;

	if (read_clipped(c, name, sizeof(name), "the attribute name") != 0 ||
	    read_value(c, str, sizeof(str), &num) != 0 ||
	    end_statement(c, "BA_DEF_DEF_") != 0)
		return -1;
	if (is_vff(name))
		c->vff_default = vff_of(str, num);
	else if (strcmp(name, "ProtocolType") == 0)
		c->db->protocol_j1939 = strcmp(str, "J1939") == 0;
	return 0;
}

/* BA_ "name" [BU_ node | BO_ id | SG_ id signal | EV_ var] value; */
static int parse_ba(struct cursor *c)
{
	char name[BKD_DBC_NAME_MAX], kind[BKD_DBC_NAME_MAX] = "", obj[BKD_DBC_NAME_MAX];
	char str[BKD_DBC_NAME_MAX * 2];
	uint64_t id = 0;
	double num;
	int line0;

	if (read_clipped(c, name, sizeof(name), "the attribute name") != 0)
		return -1;
	skip_ws(c);
	line0 = c->line;
	if (is_ident_start(*c->p)) {
		if (read_ident(c, kind, sizeof(kind), "an object type") != 0)
			return -1;
		if (strcmp(kind, "BU_") == 0 || strcmp(kind, "EV_") == 0) {
			if (read_ident(c, obj, sizeof(obj), "the object name") != 0)
				return -1;
		} else if (strcmp(kind, "BO_") == 0 || strcmp(kind, "SG_") == 0) {
			if (read_uint(c, 0xFFFFFFFFu, &id, "the message identifier") != 0)
				return -1;
			if (kind[0] == 'S' && read_ident(c, obj, sizeof(obj), "the signal name") != 0)
				return -1;
		} else {
			return fail(c, "BA_: unknown object type %s", kind);
		}
	}
	if (read_value(c, str, sizeof(str), &num) != 0 || end_statement(c, "BA_") != 0)
		return -1;
	if (kind[0] == '\0' && strcmp(name, "ProtocolType") == 0) {
		c->db->protocol_j1939 = strcmp(str, "J1939") == 0;
	} else if (strcmp(kind, "BO_") == 0 && is_vff(name)) {
		int i = find_message_by_raw_id(c->db, id);

		if (i < 0) {
			if (c->dropped_seen && id == 0xC0000000u)
				return 0;
			c->line = line0;
			return fail(c, "BA_ \"%s\" for message identifier %llu, which has no BO_",
				    name, (unsigned long long)id);
		}
		c->vff[i] = vff_of(str, num);
	}
	return 0;
}

/* SIG_VALTYPE_ id signal : type ; (0 integer, 1 float, 2 double) */
static int parse_sig_valtype(struct cursor *c)
{
	char sig[BKD_DBC_NAME_MAX];
	uint64_t id, type;

	if (read_uint(c, 0xFFFFFFFFu, &id, "the message identifier") != 0 ||
	    read_ident(c, sig, sizeof(sig), "the signal name") != 0)
		return -1;
	skip_ws(c);
	if (*c->p == ':')
		c->p++;
	if (read_uint(c, 0xFFFFFFFFu, &type, "the value type") != 0 ||
	    end_statement(c, "SIG_VALTYPE_") != 0)
		return -1;
	if (type != 0)
		return fail(c, "signal %s: floating-point signals (SIG_VALTYPE_ %llu) are not supported",
			    sig, (unsigned long long)type);
	return 0;
}

static int parse_version(struct cursor *c)
{
	return read_string(c, NULL, 0, "VERSION");
}

static int refuse_sg_mul_val(struct cursor *c)
{
	return fail(c, "extended multiplexing (SG_MUL_VAL_) is not supported");
}

/* The statements, by keyword; parse NULL: read only to be skipped, they
 * say nothing about where a value is in a frame. SG_ and BO_ are
 * parse_statement()'s own: they keep or set the current message. */
static const struct {
	const char *kw;
	int (*parse)(struct cursor *c);
} STATEMENTS[] = {
	{ "VERSION", parse_version }, { "NS_", parse_ns }, { "BS_", parse_bs },
	{ "BU_", parse_bu }, { "BA_DEF_", parse_ba_def }, { "BA_DEF_DEF_", parse_ba_def_def },
	{ "BA_", parse_ba }, { "SIG_VALTYPE_", parse_sig_valtype },
	{ "SG_MUL_VAL_", refuse_sg_mul_val },
	{ "CM_", NULL }, { "VAL_", NULL }, { "VAL_TABLE_", NULL }, { "BO_TX_BU_", NULL },
	{ "SIG_GROUP_", NULL }, { "EV_", NULL }, { "ENVVAR_DATA_", NULL },
	{ "BA_DEF_REL_", NULL }, { "BA_DEF_DEF_REL_", NULL }, { "BA_REL_", NULL },
};

static int parse_statement(struct cursor *c, const char *kw)
{
	if (strcmp(kw, "SG_") == 0)
		return parse_sg(c);
	c->cur_msg = MSG_NONE;
	if (strcmp(kw, "BO_") == 0) {
		int rc = parse_bo(c);

		if (c->cur_msg == MSG_DROPPED)
			c->dropped_seen = true;
		return rc;
	}
	for (size_t i = 0; i < sizeof(STATEMENTS) / sizeof(STATEMENTS[0]); i++) {
		if (strcmp(kw, STATEMENTS[i].kw) == 0)
			return STATEMENTS[i].parse ? STATEMENTS[i].parse(c) : skip_statement(c, kw);
	}
	return fail(c, "unsupported statement %s", kw);
}

static bool vff_is_j1939(const struct cursor *c, int v)
{
	return v == VFF_J1939_NAME || (v >= 0 && v == c->vff_j1939);
}

int dbc_parse(const char *text, const char *file, struct bkd_dbc *db, char *err, size_t errlen)
{
	struct cursor c = {
		.p = text, .line = 1, .file = file ? file : "dbc", .err = err, .errlen = errlen,
		.db = db, .cur_msg = MSG_NONE, .vff_j1939 = VFF_UNSET, .vff_default = VFF_UNSET,
	};
	char kw[BKD_DBC_NAME_MAX];

	/* entries are cleared as they are added: a whole-table memset would
	 * cost more than parsing a small file */
	db->n_msg = 0;
	db->n_sig = 0;
	db->protocol_j1939 = false;
	snprintf(db->file, sizeof(db->file), "%s", c.file);
	for (size_t i = 0; i < BKD_DBC_MAX_MESSAGES; i++)
		c.vff[i] = VFF_UNSET;
	if (!text)
		return fail(&c, "no text");
	/* a UTF-8 byte order mark, as Windows tools write one */
	if (strncmp(c.p, "\xEF\xBB\xBF", 3) == 0)
		c.p += 3;
	for (;;) {
		skip_ws(&c);
		if (*c.p == '\0')
			break;
		if (!is_ident_start(*c.p))
			return fail(&c, "unexpected '%c' where a statement starts", *c.p);
		if (read_ident(&c, kw, sizeof(kw), "a keyword") != 0 || parse_statement(&c, kw) != 0)
			return -1;
	}
	for (size_t i = 0; i < db->n_msg; i++) {
		struct bkd_dbc_message *m = &db->msg[i];

		if (!m->extended)
			m->j1939 = false;
		else if (c.vff[i] != VFF_UNSET)
			m->j1939 = vff_is_j1939(&c, c.vff[i]);
		else
			m->j1939 = m->extended &&
				   (db->protocol_j1939 || vff_is_j1939(&c, c.vff_default));
	}
	return 0;
}

int dbc_load(const char *path, char *buf, size_t buflen, struct bkd_dbc *db,
	     char *err, size_t errlen)
{
	FILE *f;
	size_t n;
	int rc;

	if (!buf || buflen < 2)
		return bkd_fail(err, errlen, "%s: no buffer to read into", path);
	f = fopen(path, "r");
	if (!f)
		return bkd_fail(err, errlen, "%s: %s", path, strerror(errno));
	n = fread(buf, 1, buflen - 1, f);
	rc = ferror(f);
	if (!rc && n == buflen - 1 && fgetc(f) != EOF) {
		fclose(f);
		return bkd_fail(err, errlen, "%s: longer than %zu bytes", path, buflen - 1);
	}
	fclose(f);
	if (rc)
		return bkd_fail(err, errlen, "%s: read error", path);
	buf[n] = '\0';
	if (memchr(buf, '\0', n))
		return bkd_fail(err, errlen, "%s: a NUL byte: not a DBC text file", path);
	return dbc_parse(buf, path, db, err, errlen);
}

const struct bkd_dbc_signal *dbc_find(const struct bkd_dbc *db, const char *ref,
				      char *err, size_t errlen)
{
	const char *dot = ref ? strchr(ref, '.') : NULL;
	size_t mlen;

	if (!dot || dot == ref || dot[1] == '\0' || strchr(dot + 1, '.')) {
		bkd_fail(err, errlen, "'%s' is not MESSAGE.SIGNAL", ref ? ref : "");
		return NULL;
	}
	mlen = (size_t)(dot - ref);
	for (size_t i = 0; i < db->n_msg; i++) {
		const struct bkd_dbc_message *m = &db->msg[i];

		if (strlen(m->name) != mlen || strncmp(m->name, ref, mlen) != 0)
			continue;
		for (unsigned k = 0; k < m->signal_count; k++) {
			if (strcmp(db->sig[m->first_signal + k].name, dot + 1) == 0)
				return &db->sig[m->first_signal + k];
		}
		bkd_fail(err, errlen, "message %s has no signal %s in %s", m->name, dot + 1, db->file);
		return NULL;
	}
	bkd_fail(err, errlen, "no message %.*s in %s", (int)mlen, ref, db->file);
	return NULL;
}

const struct bkd_dbc_message *dbc_signal_message(const struct bkd_dbc *db,
						 const struct bkd_dbc_signal *s)
{
	return &db->msg[s->message];
}

static uint64_t low_mask(unsigned length)
{
	return length >= 64 ? ~(uint64_t)0 : ((uint64_t)1 << length) - 1;
}

/* The frame bits (8 x byte + bit, bit 0 the least significant) s
 * covers, as a mask: only for signals within the first 8 bytes. */
static uint64_t signal_mask(const struct bkd_dbc_signal *s)
{
	uint64_t mask = 0;

	if (!s->big_endian)
		return s->start + s->length > 64 ? 0 : low_mask(s->length) << s->start;
	for (unsigned j = motorola_msb(s->start), n = 0; n < s->length && j < 64; j++, n++)
		mask |= (uint64_t)1 << ((j / 8) * 8 + 7 - j % 8);
	return mask;
}

const struct bkd_dbc_signal *dbc_overlap(const struct bkd_dbc *db, const struct bkd_dbc_signal *s)
{
	const struct bkd_dbc_message *m = dbc_signal_message(db, s);
	uint64_t mask = signal_mask(s);

	for (unsigned k = 0; k < m->signal_count; k++) {
		const struct bkd_dbc_signal *o = &db->sig[m->first_signal + k];

		if (o != s && (signal_mask(o) & mask) != 0)
			return o;
	}
	return NULL;
}

/* ----------------------------------------------------------- extraction */


bool dbc_raw(const struct bkd_dbc_signal *s, const uint8_t *data, size_t len, uint64_t *raw)
{
	unsigned need = dbc_signal_bytes(s);
	uint64_t v = 0;

	*raw = 0;
	if (len < need || need > 8)
		return false;
	if (s->big_endian) {
		/* byte 0 on top: linear bit i is bit 63 - i of v */
		for (unsigned i = 0; i < need; i++)
			v |= (uint64_t)data[i] << (56 - 8 * i);
		*raw = (v >> (64 - motorola_msb(s->start) - s->length)) & low_mask(s->length);
	} else {
		for (unsigned i = 0; i < need; i++)
			v |= (uint64_t)data[i] << (8 * i);
		*raw = (v >> s->start) & low_mask(s->length);
	}
	return true;
}

int64_t dbc_raw_signed(const struct bkd_dbc_signal *s, uint64_t raw)
{
	uint64_t sign;

	if (!s->is_signed || s->length >= 64)
		return (int64_t)raw;
	sign = (uint64_t)1 << (s->length - 1);
	/* (raw ^ sign) - sign: two's complement of length bits, no overflow
	 * in signed arithmetic */
	return (int64_t)((raw ^ sign) - sign);
}

double dbc_physical(const struct bkd_dbc_signal *s, uint64_t raw)
{
	double v = s->is_signed ? (double)dbc_raw_signed(s, raw) : (double)raw;
	double scaled = v * s->factor;

	return scaled + s->offset;
}

bool dbc_raw_of(const struct bkd_dbc_signal *s, double phys, uint64_t *raw)
{
	double r = nearbyint((phys - s->offset) / s->factor);
	double lo = 0, hi = ldexp(1.0, s->length) - 1;
	uint64_t bits;

	*raw = 0;
	if (s->is_signed) {
		lo = -ldexp(1.0, s->length - 1);
		hi = ldexp(1.0, s->length - 1) - 1;
	}
	if (!(r >= lo && r <= hi) || s->length > 53)
		return false;
	bits = r < 0 ? (uint64_t)(int64_t)r & low_mask(s->length) : (uint64_t)r;
	if (!(fabs(dbc_physical(s, bits) - phys) <= 1e-6 * fabs(s->factor)))
		return false;
	*raw = bits;
	return true;
}

enum bkd_j1939_range dbc_j1939_range(const struct bkd_dbc_signal *s, uint64_t raw)
{
	unsigned shift;
	uint64_t top;

	if (s->is_signed)
		return BKD_J1939_VALID;
	if (s->length == 2)
		return raw == 2 ? BKD_J1939_ERROR : raw == 3 ? BKD_J1939_NOT_AVAILABLE : BKD_J1939_VALID;
	if (s->length != 8 && s->length != 16 && s->length != 32)
		return BKD_J1939_VALID;
	/* the most significant byte decides: 0xFB..0xFD, 0xFE, 0xFF */
	shift = s->length - 8u;
	top = raw >> shift;
	if (top == 0xFF)
		return BKD_J1939_NOT_AVAILABLE;
	if (top == 0xFE)
		return BKD_J1939_ERROR;
	if (top >= 0xFB)
		return BKD_J1939_INDICATOR;
	return BKD_J1939_VALID;
}

bool dbc_j1939_fault(const struct bkd_dbc_signal *s, uint64_t raw)
{
	return dbc_j1939_range(s, raw) != BKD_J1939_VALID;
}

/* ------------------------------------------------------------- matching */

uint32_t dbc_j1939_pgn(uint32_t id)
{
	uint32_t pgn = (id >> 8) & 0x3FFFFu;

	if (((pgn >> 8) & 0xFFu) < 240)
		pgn &= ~0xFFu;
	return pgn;
}

uint8_t dbc_j1939_sa(uint32_t id)
{
	return (uint8_t)(id & 0xFFu);
}

bool dbc_frame_matches(const struct bkd_dbc_message *m, enum bkd_dbc_match how,
		       const struct bkd_frame *f)
{
	if (f->error || f->rtr || f->extended != m->extended)
		return false;
	if (how == BKD_DBC_MATCH_PGN_SA && m->extended)
		return dbc_j1939_pgn(f->id) == dbc_j1939_pgn(m->id) &&
		       dbc_j1939_sa(f->id) == dbc_j1939_sa(m->id);
	if (how == BKD_DBC_MATCH_PGN && m->extended)
		return dbc_j1939_pgn(f->id) == dbc_j1939_pgn(m->id);
	return f->id == m->id;
}

double dbc_unit_metres(const char *unit)
{
	static const struct { const char *unit; double metres; } units[] = {
		{ "m", 1.0 }, { "cm", 0.01 }, { "mm", 0.001 },
		{ "um", 1e-6 }, { "\xc2\xb5m", 1e-6 }, { "micron", 1e-6 },
	};

	for (size_t i = 0; i < sizeof(units) / sizeof(units[0]); i++) {
		if (strcmp(unit, units[i].unit) == 0)
			return units[i].metres;
	}
	return 0;
}
