/* SPDX-License-Identifier: MIT */
/*
 * dbcfile.c - see dbcfile.h: a recursive-descent reader for DBC files,
 * and the bit extraction of a signal from a frame.
 *
 * The reader walks the text with one cursor that counts lines (LF, CRLF
 * or a lone CR each end one), so that a string spanning lines (a CM_
 * comment) keeps the numbering right and every refusal names FILE:LINE.
 * Statements start with their keyword; within a statement, white space
 * including new lines separates tokens, except that an SG_ line's
 * receiver list ends at the end of its line and NS_'s list is the
 * indented lines after it. A statement that fails is reported and the
 * reader goes on at the next line that starts with a keyword, so that
 * one pass reports every problem of a file.
 *
 * No I/O but dbc_load(), no globals; the tables are allocated once per
 * parse, sized from the text.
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
/* VFrameFormat values beyond the enum's indexes: unset, and a string
 * naming J1939PG or not (BA_ and BA_DEF_DEF_ may give the enum by index
 * or by its name; resolved once BA_DEF_ has been read). */
#define VFF_UNSET (-1)
#define VFF_J1939_NAME (-2)
#define VFF_OTHER_NAME (-3)
/* J1939PG's index in the VFrameFormat values cantools assumes for an INT
 * attribute (StandardCAN, ExtendedCAN, reserved, J1939PG, ...). */
#define VFF_INT_J1939 3
/* cur_msg: no message, or one whose SG_ lines are read and dropped
 * (VECTOR__INDEPENDENT_SIG_MSG, or a BO_ that failed). */
#define MSG_NONE (-1)
#define MSG_DROPPED (-2)
/* Room kept at the end of err for "; and N more". */
#define ERR_TAIL 40

static const char INDEPENDENT_MSG[] = "VECTOR__INDEPENDENT_SIG_MSG";

struct cursor {
	const char *text;
	const char *p;
	int line;
	int stmt_line;                      /* where the current statement began */
	const char *file;
	char *err;
	size_t errlen;
	size_t errpos;                      /* end of the problems in err */
	int n_err, omitted;
	bool latin1;                        /* the text is not valid UTF-8 */
	struct bkd_dbc *db;
	int cur_msg;                        /* message SG_ lines belong to */
	const char *in_signal;              /* the SG_ being read: errors name it */
	int vff_j1939;                      /* index of "J1939PG" in the enum */
	int vff_default;                    /* BA_DEF_DEF_ "VFrameFormat" */
	bool dropped_seen;
};

static int fail_at(struct cursor *c, int line, const char *fmt, ...)
	__attribute__((format(printf, 3, 4)));

/* One more problem into err: "FILE:LINE: reason", "; " between them. */
static int fail_at(struct cursor *c, int line, const char *fmt, ...)
{
	char why[BKD_DBC_NAME_MAX * 4];
	va_list ap;
	int n;

	va_start(ap, fmt);
	vsnprintf(why, sizeof(why), fmt, ap);
	va_end(ap);
	c->n_err++;
	if (!c->err || c->errlen == 0)
		return -1;
	if (c->errpos + ERR_TAIL >= c->errlen) {
		c->omitted++;
		return -1;
	}
	n = snprintf(c->err + c->errpos, c->errlen - ERR_TAIL - c->errpos, "%s%s:%d: %s%s%s%s%s%s",
		     c->errpos ? "; " : "", c->file, line, c->in_signal ? "signal " : "",
		     c->in_signal ? c->in_signal : "", c->in_signal && c->cur_msg >= 0 ? " of " : "",
		     c->in_signal && c->cur_msg >= 0 ? c->db->msg[c->cur_msg].name : "",
		     c->in_signal ? ": " : "", why);
	if (n < 0 || c->errpos + (size_t)n >= c->errlen - ERR_TAIL) {
		c->err[c->errpos] = '\0';
		c->omitted++;
		return -1;
	}
	c->errpos += (size_t)n;
	return -1;
}

#define fail(c, ...) fail_at((c), (c)->line, __VA_ARGS__)

/* --------------------------------------------------------------- lexing */

static bool is_ident_start(char ch)
{
	return (ch >= 'A' && ch <= 'Z') || (ch >= 'a' && ch <= 'z') || ch == '_';
}

static bool is_ident_char(char ch)
{
	return is_ident_start(ch) || (ch >= '0' && ch <= '9');
}

/* Bytes of the line end at p: LF, CRLF, a lone CR; 0 if none. */
static int eol_len(const char *p)
{
	if (p[0] == '\n')
		return 1;
	if (p[0] == '\r')
		return p[1] == '\n' ? 2 : 1;
	return 0;
}

/* Blanks within a line, and a // comment up to the line's end. */
static void skip_blanks(struct cursor *c)
{
	for (;;) {
		while (*c->p == ' ' || *c->p == '\t')
			c->p++;
		if (c->p[0] != '/' || c->p[1] != '/')
			return;
		while (*c->p && !eol_len(c->p))
			c->p++;
	}
}

/* Blanks and new lines. */
static void skip_ws(struct cursor *c)
{
	for (;;) {
		int n;

		skip_blanks(c);
		n = eol_len(c->p);
		if (!n)
			return;
		c->p += n;
		c->line++;
	}
}

/* Past the end of the current line. */
static void skip_line(struct cursor *c)
{
	while (*c->p && !eol_len(c->p))
		c->p++;
	if (*c->p) {
		c->p += eol_len(c->p);
		c->line++;
	}
}

static bool at_eol(struct cursor *c)
{
	skip_blanks(c);
	return eol_len(c->p) || *c->p == '\0';
}

static int expect(struct cursor *c, char ch, const char *what)
{
	skip_ws(c);
	if (*c->p != ch)
		return fail(c, "expected '%c' %s", ch, what);
	c->p++;
	return 0;
}

/* The length of the name at p (0: none). */
static size_t ident_len(const char *p)
{
	size_t n = 0;

	if (!is_ident_start(*p))
		return 0;
	while (is_ident_char(p[n]))
		n++;
	return n;
}

/* A name into buf (size bytes with the NUL); what says what it names.
 * A longer name is clipped and *clipped set, or refused if clipped is
 * NULL. */
static int read_name(struct cursor *c, char *buf, size_t size, const char *what, bool *clipped)
{
	size_t n;

	skip_ws(c);
	n = ident_len(c->p);
	if (n == 0)
		return fail(c, "expected %s", what);
	if (n >= size && !clipped)
		return fail(c, "%s '%.*s' longer than %zu characters", what, (int)n, c->p, size - 1);
	if (clipped)
		*clipped = n >= size;
	memcpy(buf, c->p, n < size ? n : size - 1);
	buf[n < size ? n : size - 1] = '\0';
	c->p += n;
	return 0;
}

static int read_ident(struct cursor *c, char *buf, size_t size, const char *what)
{
	return read_name(c, buf, size, what, NULL);
}

/* The length of the token at p, for messages (at most 24 bytes). */
static size_t token_len(const char *p)
{
	size_t n = 0;

	while (n < 24 && p[n] && !strchr(" \t\r\n,;|()[]:\"", p[n]))
		n++;
	return n;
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
		return fail(c, "expected a number for %s, got '%.*s'", what, (int)token_len(s), s);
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
		return fail(c, "malformed number for %s: '%.*s'", what, (int)token_len(s), s);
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
			return fail(c, "%s %.*s out of range (at most %llu)", what, (int)n + 1, c->p,
				    (unsigned long long)max);
		v = v * 10 + d;
		n++;
	}
	if (is_ident_char(c->p[n]) || c->p[n] == '.')
		return fail(c, "malformed integer for %s", what);
	c->p += n;
	*out = v;
	return 0;
}

/* Whether text is valid UTF-8 (else it is read as latin-1). */
static bool utf8_valid(const unsigned char *s)
{
	while (*s) {
		int more = *s < 0x80 ? 0 : (*s & 0xE0) == 0xC0 ? 1 : (*s & 0xF0) == 0xE0 ? 2
			 : (*s & 0xF8) == 0xF0 ? 3 : -1;

		if (more < 0 || (more == 1 && *s < 0xC2))
			return false;
		s++;
		for (int i = 0; i < more; i++, s++)
			if ((*s & 0xC0) != 0x80)
				return false;
	}
	return true;
}

/* One byte of a string into buf at *n (latin-1 text as UTF-8). */
static bool put_char(const struct cursor *c, char *buf, size_t size, size_t *n, char ch)
{
	unsigned char u = (unsigned char)ch;

	if (c->latin1 && u >= 0x80) {
		if (*n + 2 >= size)
			return false;
		buf[(*n)++] = (char)(0xC0 | (u >> 6));
		buf[(*n)++] = (char)(0x80 | (u & 0x3F));
		return true;
	}
	if (*n + 1 >= size)
		return false;
	buf[(*n)++] = ch;
	return true;
}

/* A quoted string, \" and \\ escaped; it may span lines. buf NULL: skip
 * it. What does not fit in size - 1 bytes is clipped, with *clipped set
 * (clipped may be NULL). */
static int read_quoted(struct cursor *c, char *buf, size_t size, const char *what, bool *clipped)
{
	size_t n = 0;
	int line0;

	if (clipped)
		*clipped = false;
	skip_ws(c);
	if (*c->p != '"')
		return fail(c, "expected a quoted string for %s", what);
	line0 = c->line;
	c->p++;
	for (;;) {
		char ch = *c->p;

		if (ch == '\0')
			return fail_at(c, line0, "unterminated string for %s", what);
		c->p++;
		if (ch == '"')
			break;
		if (ch == '\\' && (*c->p == '"' || *c->p == '\\'))
			ch = *c->p++;
		if (ch == '\n' || (ch == '\r' && *c->p != '\n'))
			c->line++;
		if (buf && !put_char(c, buf, size, &n, ch) && clipped)
			*clipped = true;
	}
	if (buf)
		buf[n] = '\0';
	return 0;
}

/* A string or a number (an attribute value): a string into buf, or a
 * number into *num with buf set to "". */
static int read_value(struct cursor *c, char *buf, size_t size, double *num)
{
	skip_ws(c);
	*num = 0;
	if (*c->p == '"')
		return read_quoted(c, buf, size, "the attribute value", NULL);
	buf[0] = '\0';
	return read_number(c, num, "the attribute value");
}

/* cantools' keywords: what may begin a statement (and NS_'s list). */
static const char *const KEYWORDS[] = {
	"BA_", "BA_DEF_", "BA_DEF_DEF_", "BA_DEF_DEF_REL_", "BA_DEF_REL_", "BA_DEF_SGTYPE_",
	"BA_REL_", "BA_SGTYPE_", "BO_", "BO_TX_BU_", "BS_", "BU_", "BU_BO_REL_", "BU_EV_REL_",
	"BU_SG_REL_", "CAT_", "CAT_DEF_", "CM_", "ENVVAR_DATA_", "EV_", "EV_DATA_", "FILTER",
	"NS_", "NS_DESC_", "SG_", "SG_MUL_VAL_", "SGTYPE_", "SGTYPE_VAL_", "SIG_GROUP_",
	"SIG_TYPE_REF_", "SIG_VALTYPE_", "SIGTYPE_VALTYPE_", "VAL_", "VAL_TABLE_", "VERSION",
};

static bool is_keyword(const char *p, size_t n)
{
	for (size_t i = 0; i < sizeof(KEYWORDS) / sizeof(KEYWORDS[0]); i++)
		if (strlen(KEYWORDS[i]) == n && strncmp(KEYWORDS[i], p, n) == 0)
			return true;
	return false;
}

/* Whether the line at p (a line's start) begins, after blanks, with a
 * keyword. */
static bool keyword_line(const char *p)
{
	while (*p == ' ' || *p == '\t')
		p++;
	return is_keyword(p, ident_len(p));
}

static bool at_line_start(const struct cursor *c)
{
	return c->p == c->text || c->p[-1] == '\n' || c->p[-1] == '\r';
}

/* Up to and past the ';' that ends a statement, over strings. A line
 * that begins with a keyword first is the next statement: this one
 * lacks its ';' (the error names this one's line). */
static int skip_statement(struct cursor *c, const char *kw)
{
	for (;;) {
		int n = eol_len(c->p);

		if (n) {
			c->p += n;
			c->line++;
			if (keyword_line(c->p))
				return fail_at(c, c->stmt_line, "%s without its ';' (line %d starts "
					       "the next statement): add the ';'", kw, c->line);
			continue;
		}
		skip_blanks(c);
		if (*c->p == '\0')
			return fail_at(c, c->stmt_line, "%s without its ';': add the ';'", kw);
		if (*c->p == ';') {
			c->p++;
			return 0;
		}
		if (*c->p == '"') {
			if (read_quoted(c, NULL, 0, kw, NULL) != 0)
				return -1;
		} else if (!eol_len(c->p)) {
			c->p++;
		}
	}
}

static int end_statement(struct cursor *c, const char *kw)
{
	skip_blanks(c);
	if (*c->p == ';') {
		c->p++;
		return 0;
	}
	if (eol_len(c->p) || *c->p == '\0')
		return skip_statement(c, kw);
	return fail(c, "%s: expected ';', got '%c'", kw, *c->p);
}

/* Nothing else may follow on this line. */
static int end_line(struct cursor *c, const char *kw)
{
	if (!at_eol(c))
		return fail(c, "%s: unexpected '%c'", kw, *c->p);
	return 0;
}

/* ------------------------------------------------------------ the tables */

/* Room for one more entry of a table of *cap elements of size bytes. */
static int grow(struct cursor *c, void **table, size_t *cap, size_t n, size_t size)
{
	size_t want = *cap ? 2 * *cap : 64;
	void *p;

	if (n < *cap)
		return 0;
	p = realloc(*table, want * size);
	if (!p)
		return fail(c, "out of memory for %zu entries", want);
	*table = p;
	*cap = want;
	return 0;
}

static int find_message_by_raw_id(const struct bkd_dbc *db, uint64_t raw)
{
	for (size_t i = 0; i < db->n_msg; i++) {
		uint64_t r = db->msg[i].id | (db->msg[i].extended ? BKD_DBC_EXTENDED_FLAG : 0);

		if (r == raw || (db->msg[i].problems & BKD_DBC_P_BAD_ID && db->msg[i].id == raw))
			return (int)i;
	}
	return -1;
}

/* The signal named name (as the SG_ line names it) of the message with
 * BO_ identifier raw, or NULL. */
static struct bkd_dbc_signal *find_signal(struct bkd_dbc *db, uint64_t raw, const char *name)
{
	int i = find_message_by_raw_id(db, raw);

	if (i < 0)
		return NULL;
	for (uint32_t k = 0; k < db->msg[i].signal_count; k++) {
		struct bkd_dbc_signal *s = &db->sig[db->msg[i].first_signal + k];

		if (strcmp(s->name, name) == 0)
			return s;
	}
	return NULL;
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
	struct bkd_dbc_message m;
	char sender[BKD_DBC_NAME_MAX];
	uint64_t raw, dlc;
	bool clipped, sender_clipped;

	memset(&m, 0, sizeof(m));
	m.line = c->line;
	m.vff = VFF_UNSET;
	c->cur_msg = MSG_DROPPED;
	if (read_uint(c, 0xFFFFFFFFu, &raw, "the message identifier") != 0 ||
	    read_name(c, m.name, sizeof(m.name), "a message name", &clipped) != 0 ||
	    expect(c, ':', "after the message name") != 0 ||
	    read_uint(c, 0xFFFFFFFFu, &dlc, "the message length") != 0 ||
	    read_name(c, sender, sizeof(sender), "the sending node", &sender_clipped) != 0 ||
	    end_line(c, "BO_") != 0)
		return -1;
	if (strcmp(m.name, INDEPENDENT_MSG) == 0) {
		c->dropped_seen = true;
		return 0;
	}
	m.problems = clipped ? BKD_DBC_P_NAME : 0;
	if (dlc > BKD_DBC_FRAME_MAX)
		m.problems |= BKD_DBC_P_LONG_FRAME;
	m.extended = (raw & BKD_DBC_EXTENDED_FLAG) != 0;
	m.id = (uint32_t)(raw & ~(uint64_t)BKD_DBC_EXTENDED_FLAG);
	if (m.extended ? m.id > 0x1FFFFFFFu : m.id > 0x7FFu)
		m.problems |= BKD_DBC_P_BAD_ID;
	m.dlc = (uint32_t)dlc;
	m.first_signal = (uint32_t)db->n_sig;
	if (grow(c, (void **)&db->msg, &db->cap_msg, db->n_msg, sizeof(m)) != 0)
		return -1;
	db->msg[db->n_msg] = m;
	c->cur_msg = (int)db->n_msg++;
	return 0;
}

/* Receivers: names separated by commas (or blanks), to the end of the
 * line. */
static int parse_receivers(struct cursor *c)
{
	char node[BKD_DBC_NAME_MAX];
	bool clipped;

	while (!at_eol(c)) {
		if (*c->p == ',') {
			c->p++;
			continue;
		}
		if (!is_ident_start(*c->p))
			return fail(c, "SG_: unexpected '%c' in the receivers", *c->p);
		if (read_name(c, node, sizeof(node), "a receiving node", &clipped) != 0)
			return -1;
	}
	return 0;
}

/* The multiplexing of an SG_ line, between its name and ':': M, mN or
 * mNM (extended). */
static int parse_mux(struct cursor *c, struct bkd_dbc_signal *s)
{
	char mux[BKD_DBC_NAME_MAX];
	char *end;

	skip_blanks(c);
	if (*c->p == ':')
		return 0;
	if (read_ident(c, mux, sizeof(mux), "':' or a multiplexer indicator") != 0)
		return -1;
	if (strcmp(mux, "M") == 0) {
		s->mux = BKD_DBC_MULTIPLEXOR;
		return 0;
	}
	if (strcmp(mux, "m") == 0) {
		/* no N: what cantools reads as a plain signal, when its message
		 * has no multiplexor */
		s->mux = BKD_DBC_MULTIPLEXED;
		s->problems |= BKD_DBC_P_NO_MUX;
		return 0;
	}
	if (mux[0] == 'm' && mux[1] >= '0' && mux[1] <= '9') {
		unsigned long v = strtoul(mux + 1, &end, 10);

		if ((*end == '\0' || strcmp(end, "M") == 0) && v <= 0xFFFFFFFFul) {
			s->mux = BKD_DBC_MULTIPLEXED;
			s->mux_value = (uint32_t)v;
			if (*end == 'M')
				s->problems |= BKD_DBC_P_EXT_MUX;
			return 0;
		}
	}
	return fail(c, "'%s' is no multiplexer indicator (M, mN or mNM)", mux);
}

/* start|length@order sign (factor,offset) [min|max] "unit" receivers */
static int parse_layout(struct cursor *c, struct bkd_dbc_signal *s)
{
	uint64_t start, length;
	char order, sign;
	bool clipped;

	if (read_uint(c, 0xFFFF, &start, "the start bit") != 0 ||
	    expect(c, '|', "after the start bit") != 0 ||
	    read_uint(c, 0xFFFF, &length, "the length") != 0 ||
	    expect(c, '@', "after the length") != 0)
		return -1;
	order = *c->p;
	if (order != '0' && order != '1')
		return fail(c, "byte order must be @0 (Motorola) or @1 (Intel), got @%c", order);
	c->p++;
	sign = *c->p;
	if (sign != '+' && sign != '-')
		return fail(c, "expected '+' (unsigned) or '-' (signed) after @%c", order);
	c->p++;
	if (expect(c, '(', "before the factor") != 0 ||
	    read_number(c, &s->factor, "the factor") != 0 ||
	    expect(c, ',', "after the factor") != 0 ||
	    read_number(c, &s->offset, "the offset") != 0 ||
	    expect(c, ')', "after the offset") != 0 ||
	    expect(c, '[', "before the minimum") != 0 ||
	    read_number(c, &s->minimum, "the minimum") != 0 ||
	    expect(c, '|', "after the minimum") != 0 ||
	    read_number(c, &s->maximum, "the maximum") != 0 ||
	    expect(c, ']', "after the maximum") != 0 ||
	    read_quoted(c, s->unit, sizeof(s->unit), "the unit", &clipped) != 0 ||
	    parse_receivers(c) != 0)
		return -1;
	if (clipped)
		s->problems |= BKD_DBC_P_UNIT;
	s->start = (uint16_t)start;
	s->length = (uint16_t)length;
	s->big_endian = order == '0';
	s->is_signed = sign == '-';
	return 0;
}

static int parse_sg(struct cursor *c)
{
	struct bkd_dbc *db = c->db;
	struct bkd_dbc_signal s;
	struct bkd_dbc_message *m;
	bool clipped;

	memset(&s, 0, sizeof(s));
	s.line = c->line;
	if (c->cur_msg == MSG_NONE)
		return fail(c, "SG_ outside a message (it must follow its BO_)");
	if (read_name(c, s.name, sizeof(s.name), "a signal name", &clipped) != 0)
		return -1;
	c->in_signal = s.name;
	if (parse_mux(c, &s) != 0 || expect(c, ':', "after the signal name") != 0 ||
	    parse_layout(c, &s) != 0) {
		c->in_signal = NULL;
		return -1;
	}
	c->in_signal = NULL;
	if (clipped)
		s.problems |= BKD_DBC_P_NAME;
	if (c->cur_msg == MSG_DROPPED)
		return 0;
	m = &db->msg[c->cur_msg];
	if (s.length < 1 || s.length > 64)
		s.problems |= BKD_DBC_P_LENGTH;
	else if (dbc_signal_bytes(&s) > m->dlc)
		s.problems |= BKD_DBC_P_NOT_IN_FRAME;
	if (grow(c, (void **)&db->sig, &db->cap_sig, db->n_sig, sizeof(s)) != 0)
		return -1;
	s.message = (uint32_t)c->cur_msg;
	db->sig[db->n_sig++] = s;
	m->signal_count++;
	return 0;
}

/* NS_ : the new-symbol list: every token up to the next name followed
 * by ':' (BS_:, or BU_: where BS_ is left out), as cantools reads it. */
static int parse_ns(struct cursor *c)
{
	if (expect(c, ':', "after NS_") != 0)
		return -1;
	for (;;) {
		size_t n;
		const char *q;

		skip_ws(c);
		if (*c->p == '\0')
			return 0;
		n = ident_len(c->p);
		if (n == 0) {
			c->p++;
			continue;
		}
		for (q = c->p + n; *q == ' ' || *q == '\t'; q++)
			;
		if (*q == ':')
			return 0;
		c->p += n;
	}
}

static int parse_bs(struct cursor *c)
{
	if (expect(c, ':', "after BS_") != 0)
		return -1;
	skip_line(c);
	return 0;
}

/* BU_ : node names, on its line and the lines after it, up to the next
 * keyword. */
static int parse_bu(struct cursor *c)
{
	char node[BKD_DBC_NAME_MAX];
	bool clipped;

	skip_blanks(c);
	if (*c->p != ':')
		return fail(c, "expected ':' after BU_");
	c->p++;
	for (;;) {
		skip_ws(c);
		if (*c->p == ',') {
			c->p++;
			continue;
		}
		if (!is_ident_start(*c->p) || is_keyword(c->p, ident_len(c->p)))
			return 0;
		if (read_name(c, node, sizeof(node), "a node name", &clipped) != 0)
			return -1;
	}
}

static bool is_vff(const char *name)
{
	return strcmp(name, "VFrameFormat") == 0;
}

/* BA_DEF_ [BU_|BO_|SG_|EV_] "name" TYPE ...; VFrameFormat's J1939PG: its
 * index in an ENUM's values, or cantools' fixed index for an INT. */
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
	if (read_quoted(c, name, sizeof(name), "the attribute name", NULL) != 0 ||
	    read_ident(c, type, sizeof(type), "the attribute type") != 0)
		return -1;
	if (is_vff(name) && strcmp(kind, "BO_") == 0 && strcmp(type, "INT") == 0)
		c->vff_j1939 = VFF_INT_J1939;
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
		if (read_quoted(c, value, sizeof(value), "an enum value", NULL) != 0)
			return -1;
		if (strcmp(value, "J1939PG") == 0)
			c->vff_j1939 = i;
	}
}

static int vff_of(const char *str, double num)
{
	if (str[0])
		return strcmp(str, "J1939PG") == 0 ? VFF_J1939_NAME : VFF_OTHER_NAME;
	if (num < 0 || num > 1e6 || num != floor(num))
		return VFF_OTHER_NAME;
	return (int)num;
}

static int parse_ba_def_def(struct cursor *c)
{
	char name[BKD_DBC_NAME_MAX], str[BKD_DBC_NAME_MAX * 2];
	double num;

	if (read_quoted(c, name, sizeof(name), "the attribute name", NULL) != 0 ||
	    read_value(c, str, sizeof(str), &num) != 0 ||
	    end_statement(c, "BA_DEF_DEF_") != 0)
		return -1;
	if (is_vff(name))
		c->vff_default = vff_of(str, num);
	else if (strcmp(name, "ProtocolType") == 0)
		c->db->protocol_j1939 = strcmp(str, "J1939") == 0;
	return 0;
}

/* A message's long name (BA_ "SystemMessageLongSymbol" BO_ id "name"). */
static void set_long_name(struct bkd_dbc_message *m, const char *str, size_t len)
{
	size_t n = len < sizeof(m->name) ? len : sizeof(m->name) - 1;

	m->problems &= ~(uint32_t)BKD_DBC_P_NAME;
	if (len >= sizeof(m->name))
		m->problems |= BKD_DBC_P_NAME;
	memcpy(m->name, str, n);
	m->name[n] = '\0';
}

/* What a BA_ says that bucketd uses; at: where its value's string is. */
static void apply_ba(struct cursor *c, const char *name, const char *kind, uint64_t id,
		     const char *obj, const char *str, double num, const char *at)
{
	struct bkd_dbc *db = c->db;
	int i = strcmp(kind, "BO_") == 0 ? find_message_by_raw_id(db, id) : -1;
	struct bkd_dbc_signal *s;

	if (kind[0] == '\0' && strcmp(name, "ProtocolType") == 0) {
		db->protocol_j1939 = strcmp(str, "J1939") == 0;
	} else if (i >= 0 && is_vff(name)) {
		db->msg[i].vff = vff_of(str, num);
	} else if (i >= 0 && strcmp(name, "SystemMessageLongSymbol") == 0 && str[0]) {
		set_long_name(&db->msg[i], str, strlen(str));
	} else if (strcmp(kind, "SG_") == 0 && strcmp(name, "SystemSignalLongSymbol") == 0 &&
		   str[0] && (s = find_signal(db, id, obj)) != NULL) {
		/* applied when the file is read: later statements name the
		 * signal by its short name */
		s->long_name_at = (size_t)(at - c->text) + 1;
	}
}

/* BA_ "name" [BU_ node | BO_ id | SG_ id signal | EV_ var] value; */
static int parse_ba(struct cursor *c)
{
	char name[BKD_DBC_NAME_MAX], kind[BKD_DBC_NAME_MAX] = "", obj[BKD_DBC_NAME_MAX] = "";
	char str[BKD_DBC_NAME_MAX + 1];
	uint64_t id = 0;
	double num;
	const char *at;

	if (read_quoted(c, name, sizeof(name), "the attribute name", NULL) != 0)
		return -1;
	skip_ws(c);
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
	skip_ws(c);
	at = c->p;
	if (read_value(c, str, sizeof(str), &num) != 0 || end_statement(c, "BA_") != 0)
		return -1;
	apply_ba(c, name, kind, id, obj, str, num, at);
	return 0;
}

/* SIG_VALTYPE_ id signal : type ; (0 integer, 1 float, 2 double) */
static int parse_sig_valtype(struct cursor *c)
{
	char sig[BKD_DBC_NAME_MAX];
	uint64_t id, type;
	struct bkd_dbc_signal *s;

	if (read_uint(c, 0xFFFFFFFFu, &id, "the message identifier") != 0 ||
	    read_ident(c, sig, sizeof(sig), "the signal name") != 0)
		return -1;
	skip_ws(c);
	if (*c->p == ':')
		c->p++;
	if (read_uint(c, 0xFFFFFFFFu, &type, "the value type") != 0 ||
	    end_statement(c, "SIG_VALTYPE_") != 0)
		return -1;
	if (type > BKD_DBC_FLOAT64)
		return fail_at(c, c->stmt_line, "signal %s: SIG_VALTYPE_ %llu is none of 0 (integer), "
			       "1 (float), 2 (double)", sig, (unsigned long long)type);
	s = find_signal(c->db, id, sig);
	if (!s)
		return 0;
	s->value_type = (uint8_t)type;
	if ((type == BKD_DBC_FLOAT32 && s->length != 32) || (type == BKD_DBC_FLOAT64 && s->length != 64))
		s->problems |= BKD_DBC_P_FLOAT_LENGTH;
	return 0;
}

/* SG_MUL_VAL_ id signal multiplexor ranges ; : extended multiplexing,
 * which bucketd does not map. */
static int parse_sg_mul_val(struct cursor *c)
{
	char sig[BKD_DBC_NAME_MAX];
	uint64_t id;
	struct bkd_dbc_signal *s;

	if (read_uint(c, 0xFFFFFFFFu, &id, "the message identifier") != 0 ||
	    read_ident(c, sig, sizeof(sig), "the signal name") != 0)
		return -1;
	s = find_signal(c->db, id, sig);
	if (s)
		s->problems |= BKD_DBC_P_EXT_MUX;
	return skip_statement(c, "SG_MUL_VAL_");
}

static int parse_version(struct cursor *c)
{
	return read_quoted(c, NULL, 0, "VERSION", NULL);
}

/* The statements bucketd reads, by keyword; every other keyword is a
 * statement read only to be skipped. SG_ and BO_ are parse_statement()'s
 * own: they keep or set the current message. */
static const struct {
	const char *kw;
	int (*parse)(struct cursor *c);
} STATEMENTS[] = {
	{ "VERSION", parse_version }, { "NS_", parse_ns }, { "BS_", parse_bs },
	{ "BU_", parse_bu }, { "BA_DEF_", parse_ba_def }, { "BA_DEF_DEF_", parse_ba_def_def },
	{ "BA_", parse_ba }, { "SIG_VALTYPE_", parse_sig_valtype },
	{ "SG_MUL_VAL_", parse_sg_mul_val },
};

static int parse_statement(struct cursor *c, const char *kw)
{
	if (strcmp(kw, "SG_") == 0)
		return parse_sg(c);
	c->cur_msg = MSG_NONE;
	if (strcmp(kw, "BO_") == 0)
		return parse_bo(c);
	for (size_t i = 0; i < sizeof(STATEMENTS) / sizeof(STATEMENTS[0]); i++) {
		if (strcmp(kw, STATEMENTS[i].kw) == 0)
			return STATEMENTS[i].parse(c);
	}
	if (is_keyword(kw, strlen(kw)))
		return skip_statement(c, kw);
	return fail(c, "unknown statement %s", kw);
}

/* After a failed statement: on at the next line that begins with a
 * keyword (this one, if the failure stopped at its start). */
static void resync(struct cursor *c)
{
	if (at_line_start(c) && keyword_line(c->p))
		return;
	do
		skip_line(c);
	while (*c->p && !keyword_line(c->p));
}

/* ------------------------------------------------- after the last line */

/* The signals' long names, read again from the text where their BA_
 * gave them. */
static void apply_long_names(struct cursor *c)
{
	for (size_t i = 0; i < c->db->n_sig; i++) {
		struct bkd_dbc_signal *s = &c->db->sig[i];
		struct cursor at = *c;
		bool clipped;

		if (!s->long_name_at)
			continue;
		at.p = c->text + s->long_name_at - 1;
		at.err = NULL;
		if (read_quoted(&at, s->name, sizeof(s->name), "a long name", &clipped) == 0)
			s->problems = (s->problems & ~(uint32_t)BKD_DBC_P_NAME) |
				      (clipped ? BKD_DBC_P_NAME : 0);
		s->long_name_at = 0;
	}
}

/* Names and identifiers given twice, and the multiplexor of each
 * message (one at most). */
static void mark_duplicates(struct bkd_dbc *db)
{
	for (size_t i = 0; i < db->n_msg; i++) {
		struct bkd_dbc_message *m = &db->msg[i];
		struct bkd_dbc_signal *sig = &db->sig[m->first_signal];
		unsigned muxes = 0;

		for (size_t j = 0; j < i; j++) {
			uint32_t both = 0;

			if (strcmp(db->msg[j].name, m->name) == 0)
				both |= BKD_DBC_P_DUP_MESSAGE;
			if (db->msg[j].id == m->id && db->msg[j].extended == m->extended)
				both |= BKD_DBC_P_DUP_ID;
			m->problems |= both;
			db->msg[j].problems |= both;
		}
		for (uint32_t k = 0; k < m->signal_count; k++) {
			muxes += sig[k].mux == BKD_DBC_MULTIPLEXOR;
			for (uint32_t l = 0; l < k; l++) {
				if (strcmp(sig[k].name, sig[l].name) != 0)
					continue;
				sig[k].problems |= BKD_DBC_P_DUP_SIGNAL;
				sig[l].problems |= BKD_DBC_P_DUP_SIGNAL;
			}
		}
		if (muxes > 1)
			m->problems |= BKD_DBC_P_MUXES;
		for (uint32_t k = 0; k < m->signal_count && muxes == 0; k++)
			if (sig[k].mux == BKD_DBC_MULTIPLEXED)
				sig[k].problems |= BKD_DBC_P_NO_MUX;
	}
}

static bool vff_is_j1939(const struct cursor *c, int v)
{
	return v == VFF_J1939_NAME || (v >= 0 && v == c->vff_j1939);
}

static void finish(struct cursor *c)
{
	struct bkd_dbc *db = c->db;

	apply_long_names(c);
	mark_duplicates(db);
	for (size_t i = 0; i < db->n_msg; i++) {
		struct bkd_dbc_message *m = &db->msg[i];

		if (!m->extended)
			m->j1939 = false;
		else if (m->vff != VFF_UNSET)
			m->j1939 = vff_is_j1939(c, m->vff);
		else
			m->j1939 = db->protocol_j1939 || vff_is_j1939(c, c->vff_default);
	}
}

void dbc_free(struct bkd_dbc *db)
{
	free(db->msg);
	free(db->sig);
	db->msg = NULL;
	db->sig = NULL;
	db->n_msg = db->cap_msg = db->n_sig = db->cap_sig = 0;
}

/* The statements of the text, each problem reported, to its end. */
static void parse_all(struct cursor *c)
{
	char kw[BKD_DBC_NAME_MAX];

	for (;;) {
		skip_ws(c);
		if (*c->p == '\0')
			return;
		c->stmt_line = c->line;
		if (!is_ident_start(*c->p))
			fail(c, "unexpected '%c' where a statement starts", *c->p);
		else if (read_ident(c, kw, sizeof(kw), "a keyword") == 0 && parse_statement(c, kw) == 0)
			continue;
		resync(c);
	}
}

int dbc_parse(const char *text, const char *file, struct bkd_dbc *db, char *err, size_t errlen)
{
	struct cursor c = {
		.text = text, .p = text, .line = 1, .file = file ? file : "dbc", .err = err,
		.errlen = errlen, .db = db, .cur_msg = MSG_NONE, .vff_j1939 = VFF_UNSET,
		.vff_default = VFF_UNSET,
	};

	if (err && errlen)
		err[0] = '\0';
	db->n_msg = 0;
	db->n_sig = 0;
	db->protocol_j1939 = false;
	snprintf(db->file, sizeof(db->file), "%s", c.file);
	if (!text)
		return fail(&c, "no text");
	/* a UTF-8 byte order mark, as Windows tools write one */
	if (strncmp(c.p, "\xEF\xBB\xBF", 3) == 0)
		c.p += 3;
	c.latin1 = !utf8_valid((const unsigned char *)c.p);
	parse_all(&c);
	if (c.n_err) {
		if (c.omitted && c.err)
			snprintf(c.err + c.errpos, c.errlen - c.errpos, "; and %d more", c.omitted);
		return -1;
	}
	finish(&c);
	return 0;
}

int dbc_load(const char *path, struct bkd_dbc *db, char *err, size_t errlen)
{
	FILE *f = fopen(path, "rb");
	char *buf = NULL;
	long size = -1;
	size_t n = 0;
	int rc = 0;

	if (!f)
		return bkd_fail(err, errlen, "%s: %s", path, strerror(errno));
	if (fseek(f, 0, SEEK_END) == 0)
		size = ftell(f);
	if (size < 0 || fseek(f, 0, SEEK_SET) != 0)
		rc = bkd_fail(err, errlen, "%s: not a file bucketd can read (no size)", path);
	else if (size > BKD_DBC_FILE_MAX)
		rc = bkd_fail(err, errlen, "%s: %ld bytes, more than the %d MiB of any DBC: check the "
			      "path", path, size, BKD_DBC_FILE_MAX >> 20);
	else if (!(buf = malloc((size_t)size + 1)))
		rc = bkd_fail(err, errlen, "%s: out of memory for %ld bytes", path, size);
	else if ((n = fread(buf, 1, (size_t)size, f)) != (size_t)size || ferror(f))
		rc = bkd_fail(err, errlen, "%s: read error", path);
	fclose(f);
	if (rc == 0) {
		buf[n] = '\0';
		if (memchr(buf, '\0', n))
			rc = bkd_fail(err, errlen, "%s: a NUL byte: not a DBC text file", path);
		else
			rc = dbc_parse(buf, path, db, err, errlen);
	}
	free(buf);
	return rc;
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

const struct bkd_dbc_signal *dbc_multiplexor(const struct bkd_dbc *db,
					     const struct bkd_dbc_message *m)
{
	if (m->problems & BKD_DBC_P_MUXES)
		return NULL;
	for (uint32_t k = 0; k < m->signal_count; k++)
		if (db->sig[m->first_signal + k].mux == BKD_DBC_MULTIPLEXOR)
			return &db->sig[m->first_signal + k];
	return NULL;
}

/* Each problem: what is wrong, and what to do about it. */
static const struct {
	uint32_t bit;
	const char *what;
} PROBLEMS[] = {
	{ BKD_DBC_P_NOT_IN_FRAME, "reaches past the message's %u bytes: correct its start "
	  "bit, length or the message's length" },
	{ BKD_DBC_P_DUP_SIGNAL, "defined twice in its message: rename one" },
	{ BKD_DBC_P_NAME, "name longer than 127 characters: shorten it" },
	{ BKD_DBC_P_UNIT, "unit longer than 63 bytes: shorten it" },
	{ BKD_DBC_P_FLOAT_LENGTH, "SIG_VALTYPE_ says float (32 bits) or double (64 bits), "
	  "and the length is neither: correct one of them" },
	{ BKD_DBC_P_EXT_MUX, "extended multiplexing (mNM or SG_MUL_VAL_), which bucketd does "
	  "not read: map a signal of a simply multiplexed (M, mN) or plain message" },
	{ BKD_DBC_P_NO_MUX, "multiplexed (mN) in a message without a multiplexor (M), or "
	  "without its N: mark the multiplexor, give the N" },
	{ BKD_DBC_P_LENGTH, "length %u bits, not 1..64: correct it" },
	{ BKD_DBC_P_DUP_MESSAGE, "the message's name is given twice in the file: rename one" },
	{ BKD_DBC_P_DUP_ID, "the message's identifier is given twice in the file: remove one" },
	{ BKD_DBC_P_MUXES, "its message has more than one multiplexor (M): keep one" },
	{ BKD_DBC_P_BAD_ID, "the message's identifier is neither 11-bit nor a flagged 29-bit "
	  "one: correct it" },
};

/* Why a message longer than 8 bytes cannot be mapped. */
static const char *long_frame_why(const struct bkd_dbc_message *m)
{
	if (m->j1939 || m->extended)
		return "%u bytes: a J1939 transport (multi-packet) group, which bucketd does not "
		       "reassemble: map a signal of a single-frame (at most 8 bytes) message";
	return "%u bytes: a CAN FD frame; bucketd reads classic CAN (at most 8 bytes): "
	       "map a signal of a classic frame";
}

/* s's own problems and its message's, appended to why at *pos. */
static void describe(const struct bkd_dbc *db, const struct bkd_dbc_signal *s, char *why,
		     size_t whylen, size_t *pos)
{
	const struct bkd_dbc_message *m = dbc_signal_message(db, s);
	const size_t np = sizeof(PROBLEMS) / sizeof(PROBLEMS[0]);
	uint32_t p = s->problems | m->problems;

	for (size_t i = 0; i <= np; i++) {
		uint32_t bit = i < np ? PROBLEMS[i].bit : BKD_DBC_P_LONG_FRAME;
		const char *what = i < np ? PROBLEMS[i].what : long_frame_why(m);
		char one[256];
		int n;

		if (!(p & bit))
			continue;
		snprintf(one, sizeof(one), what, bit == BKD_DBC_P_LENGTH ? s->length : m->dlc);
		n = snprintf(why + *pos, whylen > *pos ? whylen - *pos : 0, "%s%s:%d: %s.%s: %s",
			     *pos ? "; " : "", db->file, bit & s->problems ? s->line : m->line, m->name,
			     s->name, one);
		if (n > 0)
			*pos += (size_t)n;
		if (*pos >= whylen)
			*pos = whylen ? whylen - 1 : 0;
	}
}

int dbc_mappable(const struct bkd_dbc *db, const struct bkd_dbc_signal *s, char *why,
		 size_t whylen)
{
	const struct bkd_dbc_signal *mux = NULL;
	size_t pos = 0;

	if (whylen)
		why[0] = '\0';
	if (s->mux == BKD_DBC_MULTIPLEXED)
		mux = dbc_multiplexor(db, dbc_signal_message(db, s));
	describe(db, s, why, whylen, &pos);
	if (mux && mux->problems)
		describe(db, mux, why, whylen, &pos);
	return s->problems || dbc_signal_message(db, s)->problems || (mux && mux->problems) ? -1 : 0;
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

		if (o == s || (signal_mask(o) & mask) == 0)
			continue;
		if (s->mux == BKD_DBC_MULTIPLEXED && o->mux == BKD_DBC_MULTIPLEXED &&
		    s->mux_value != o->mux_value)
			continue;  /* never in the same frame */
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
	if (len < need || need > BKD_DBC_FRAME_MAX || s->length < 1 || s->length > 64)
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

/* The IEEE number the raw bits of a float signal are. */
static double float_value(const struct bkd_dbc_signal *s, uint64_t raw)
{
	if (s->value_type == BKD_DBC_FLOAT32) {
		uint32_t b = (uint32_t)raw;
		float f;

		memcpy(&f, &b, sizeof(f));
		return (double)f;
	} else {
		double d;

		memcpy(&d, &raw, sizeof(d));
		return d;
	}
}

double dbc_physical(const struct bkd_dbc_signal *s, uint64_t raw)
{
	double v = s->value_type != BKD_DBC_INTEGER ? float_value(s, raw)
		   : s->is_signed ? (double)dbc_raw_signed(s, raw) : (double)raw;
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
	if (!(r >= lo && r <= hi) || s->length > 53 || s->value_type != BKD_DBC_INTEGER)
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

	if (s->is_signed || s->value_type != BKD_DBC_INTEGER)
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

bool dbc_frame_has(const struct bkd_dbc_signal *s, const struct bkd_dbc_signal *mux,
		   const struct bkd_frame *f)
{
	uint64_t v;

	if (s->mux != BKD_DBC_MULTIPLEXED)
		return true;
	return mux && dbc_raw(mux, f->data, f->len, &v) && v == s->mux_value;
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
		{ "um", 1e-6 }, { "\xc2\xb5m", 1e-6 }, { "\xce\xbcm", 1e-6 }, { "micron", 1e-6 },
	};

	for (size_t i = 0; i < sizeof(units) / sizeof(units[0]); i++) {
		if (strcmp(unit, units[i].unit) == 0)
			return units[i].metres;
	}
	return 0;
}
