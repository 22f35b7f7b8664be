/* SPDX-License-Identifier: MIT */
/*
 * config_value.c - the text of one key into its field of struct
 * bkd_config, by the kind of its row in the key table (config.c): numbers
 * (the whole text, finite), pins "x, y", integers and J1939 addresses
 * (decimal, or hex after 0x), address ranges, 64-bit NAMEs, lists, booleans
 * and enum names. Each refusal is a reason without the key, which the
 * caller (config.c, assign()) prefixes with the line, section and key.
 */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bucketd/config.h"
#include "config_impl.h"

/*
 * One number, the whole of s. strtod() alone would accept "1.5x" as 1.5
 * and "nan" as a number; both are refused here with their own reason.
 */
static const char *parse_real(const char *s, double *out)
{
	char *end;

	if (*s == '\0')
		return "expected a number, got nothing";
	errno = 0;
	*out = strtod(s, &end);
	if (end == s)
		return "not a number";
	while (is_space(*end))
		end++;
	if (*end != '\0')
		return "trailing garbage after the number";
	if (!isfinite(*out))
		return "not finite";
	/* ERANGE on underflow gives a usable (tiny) value; overflow is inf above. */
	return NULL;
}

/* "'newton' or 'robust'": the names of an enum key's table. */
static const char *names_text(const struct key *k, char *buf, size_t len)
{
	size_t n, used = 0, shown = 0, left = 0;
	const char *const *names = k->names(&n);

	buf[0] = '\0';
	for (size_t i = 0; i < n; i++)
		left += names[i] != NULL;
	for (size_t i = 0; i < n && used < len; i++) {
		if (!names[i])
			continue;
		shown++;
		used += (size_t)snprintf(buf + used, len - used, "%s'%s'",
					 shown == 1 ? "" : shown == left ? " or " : ", ", names[i]);
	}
	return buf;
}

static const char *set_pin(const char *v, double *xy)
{
	char buf[LINE_MAX_LEN];
	char *comma;
	double x, y;

	snprintf(buf, sizeof(buf), "%s", v);
	comma = strchr(buf, ',');
	if (!comma || strchr(comma + 1, ','))
		return "expected 'x, y'";
	*comma = '\0';
	if (parse_real(trim(buf), &x) || parse_real(trim(comma + 1), &y))
		return "expected 'x, y'";
	xy[0] = x;
	xy[1] = y;
	return NULL;
}

/* strtol() in base 10, or in base 16 after "0x" when hex is allowed: J1939
 * addresses read as decimal or, with 0x, as hex, as J1939 documents write
 * them; a leading 0 is never octal ("010" is 10). *end == v: no number. */
static long read_long(const char *v, bool hex, char **end)
{
	errno = 0;
	if (hex && v[0] == '0' && (v[1] == 'x' || v[1] == 'X')) {
		if (!isxdigit((unsigned char)v[2])) {
			*end = (char *)v;
			return 0;
		}
		return strtol(v + 2, end, 16);
	}
	return strtol(v, end, 10);
}

/* One address of a range, 0..255 (the exact bound is check_key()'s). */
static const char *read_address(const char *v, char **end, uint8_t *out)
{
	long n = read_long(v, true, end);

	if (*end == v)
		return "expected 'LO-HI' or 'none'";
	if (errno == ERANGE || n < 0 || n > 255)
		return "out of range";
	*out = (uint8_t)n;
	return NULL;
}

/* "128-247", "0x80 - 0xF7" or "none". */
static const char *set_range(const char *v, struct bkd_addr_range *out)
{
	struct bkd_addr_range a = { .set = true };
	const char *why;
	char *p;

	if (strcmp(v, "none") == 0) {
		*out = (struct bkd_addr_range){ .set = false };
		return NULL;
	}
	if ((why = read_address(v, &p, &a.lo)))
		return why;
	while (is_space(*p))
		p++;
	if (*p++ != '-')
		return "expected 'LO-HI' or 'none'";
	while (is_space(*p))
		p++;
	if ((why = read_address(p, &p, &a.hi)))
		return why;
	while (is_space(*p))
		p++;
	if (*p != '\0')
		return "trailing garbage after the range";
	*out = a;
	return NULL;
}

/* A 64-bit NAME: up to 16 hex digits, "0x" optional. */
static const char *set_name64(const char *v, uint64_t *out)
{
	uint64_t n = 0;
	int digits = 0;

	if (v[0] == '0' && (v[1] == 'x' || v[1] == 'X'))
		v += 2;
	for (; isxdigit((unsigned char)*v); v++, digits++) {
		int d = isdigit((unsigned char)*v) ? *v - '0' : tolower((unsigned char)*v) - 'a' + 10;

		n = n << 4 | (uint64_t)d;
	}
	if (digits == 0 || *v != '\0')
		return "expected the 64-bit NAME in hex (up to 16 digits)";
	if (digits > 16)
		return "more than 16 hex digits (64 bits)";
	*out = n;
	return NULL;
}

static const char *set_integer(const struct key *k, const char *v, void *field)
{
	char *end;
	long n;

	n = read_long(v, k->kind == K_ADDR, &end);
	if (end == v)
		return "not an integer";
	while (is_space(*end))
		end++;
	if (*end == '.' || *end == 'e' || *end == 'E')
		return "not an integer";
	if (*end != '\0')
		return "trailing garbage after the number";
	/* Gross overflow here; the exact range is check_key()'s, with its message. */
	if (errno == ERANGE || n < -1000000 || n > 1000000 ||
	    (k->kind == K_ADDR && (n < 0 || n > 255)))
		return "out of range";
	if (k->kind == K_INT)
		*(int *)field = (int)n;
	else
		*(uint8_t *)field = (uint8_t)n;
	return NULL;
}

#define STR_(x) #x
#define XSTR_(x) STR_(x)

/* "0, 3, 0x10": numbers separated by commas, at most BKD_INPUT_OK_MAX. */
static const char *set_list(const char *v, struct bkd_real_list *out)
{
	char buf[LINE_MAX_LEN];
	char *p = buf, *comma;
	struct bkd_real_list l = { .n = 0 };

	snprintf(buf, sizeof(buf), "%s", v);
	for (;;) {
		comma = strchr(p, ',');
		if (comma)
			*comma = '\0';
		if (l.n == BKD_INPUT_OK_MAX)
			return "more values than a list holds (" XSTR_(BKD_INPUT_OK_MAX) ")";
		if (parse_real(trim(p), &l.v[l.n]))
			return "expected numbers separated by commas";
		l.n++;
		if (!comma)
			break;
		p = comma + 1;
	}
	*out = l;
	return NULL;
}

/* geometry_cov: exactly BKD_GEOM_NCOV numbers (a covariance's check is
 * check_cov()'s, in config.c). */
static const char *set_cov(const char *v, struct bkd_geom_cov *out)
{
	static const char *const why = "expected 21 numbers separated by commas";
	char buf[LINE_MAX_LEN];
	char *p = buf, *comma;
	struct bkd_geom_cov c = { .set = true };
	int n = 0;

	_Static_assert(BKD_GEOM_NCOV == 21, "the message counts the numbers");
	snprintf(buf, sizeof(buf), "%s", v);
	for (;;) {
		comma = strchr(p, ',');
		if (comma)
			*comma = '\0';
		if (n == BKD_GEOM_NCOV || parse_real(trim(p), &c.v[n]))
			return why;
		n++;
		if (!comma)
			break;
		p = comma + 1;
	}
	if (n != BKD_GEOM_NCOV)
		return why;
	*out = c;
	return NULL;
}

static const char *set_bool(const char *v, bool *out)
{
	static const char *const yes[] = { "yes", "true", "1" };
	static const char *const no[] = { "no", "false", "0" };

	for (size_t i = 0; i < sizeof(yes) / sizeof(yes[0]); i++) {
		if (strcmp(v, yes[i]) == 0) {
			*out = true;
			return NULL;
		}
		if (strcmp(v, no[i]) == 0) {
			*out = false;
			return NULL;
		}
	}
	return "expected yes/no, true/false or 1/0";
}

/* Store the text value v of key k into cfg, or explain why not (into buf
 * when the reason is composed). */
const char *config_set_value(const struct key *k, const char *v, struct bkd_config *cfg,
			     char *buf, size_t len)
{
	char *base = (char *)cfg + k->off;
	double x;
	const char *why;
	int e;

	switch (k->kind) {
	case K_NAME:
		if (strlen(v) >= BKD_NAME_MAX)
			return "too long";
		strcpy(base, v);
		return NULL;
	case K_REAL:
		if ((why = parse_real(v, &x)))
			return why;
		*(double *)(void *)base = x;
		return NULL;
	case K_SCALE:
		if ((why = parse_real(v, &x)))
			return why;
		if (x == 0.0)
			return "must not be 0 (leave the key out for the unit's scale)";
		*(double *)(void *)base = x;
		return NULL;
	case K_REF:
	case K_PATH:
		if (strlen(v) >= (k->kind == K_REF ? BKD_INPUT_REF_MAX : BKD_PATH_MAX))
			return "too long";
		strcpy(base, v);
		return NULL;
	case K_LIST:
		return set_list(v, (struct bkd_real_list *)(void *)base);
	case K_COV:
		return set_cov(v, (struct bkd_geom_cov *)(void *)base);
	case K_PIN:
		return set_pin(v, (double *)(void *)base);
	case K_INT:
	case K_ADDR:
		return set_integer(k, v, base);
	case K_BOOL:
		return set_bool(v, (bool *)(void *)base);
	case K_NAME64:
		return set_name64(v, (uint64_t *)(void *)base);
	case K_ARANGE:
		return set_range(v, (struct bkd_addr_range *)(void *)base);
	case K_ENUM: {
		size_t n;
		const char *const *names = k->names(&n);

		for (e = 0; (size_t)e < n; e++) {
			if (names[e] && strcmp(names[e], v) == 0) {
				*(int *)(void *)base = e;
				return NULL;
			}
		}
		snprintf(buf, len, "expected ");
		names_text(k, buf + strlen(buf), len - strlen(buf));
		return buf;
	}
	}
	return "internal: unknown kind";
}
