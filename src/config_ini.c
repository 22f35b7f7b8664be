/* SPDX-License-Identifier: MIT */
/*
 * config_ini.c - the INI syntax of the configuration, line by line:
 * "[section]" headers and "key = value" pairs, ';' and '#' comments,
 * white space trimmed, lines of at most LINE_MAX_LEN - 1 characters. What
 * the sections and keys mean is the key table's (config.c), which reads
 * the items one by one (config_ini_next()).
 *
 * Pure: works on a string, the state in the caller's struct config_ini.
 */
#include <string.h>

#include "bucketd/errmsg.h"
#include "config_impl.h"

void config_ini_start(struct config_ini *r, const char *text)
{
	r->p = text;
	r->line = 0;
}

/* "[name]", s its trimmed line: the name between the brackets, trimmed. */
static int read_section(struct config_ini *r, char *s, struct config_ini_item *it, char *err,
			size_t errlen)
{
	char *close = strchr(s, ']');

	if (!close)
		return bkd_fail(err, errlen, "line %d: section header without ']'", r->line);
	if (*trim(close + 1) != '\0')
		return bkd_fail(err, errlen, "line %d: trailing garbage after the section header",
				r->line);
	*close = '\0';
	*it = (struct config_ini_item){ .section = true, .name = trim(s + 1), .value = NULL };
	return 1;
}

/* "key = value", s its trimmed line: both trimmed, the key not empty. */
static int read_pair(struct config_ini *r, char *s, struct config_ini_item *it, char *err,
		     size_t errlen)
{
	char *eq = strchr(s, '=');

	if (!eq)
		return bkd_fail(err, errlen, "line %d: expected 'key = value', got '%.64s'", r->line, s);
	*eq = '\0';
	*it = (struct config_ini_item){ .section = false, .name = trim(s), .value = trim(eq + 1) };
	if (*it->name == '\0')
		return bkd_fail(err, errlen, "line %d: a value without a key", r->line);
	return 1;
}

int config_ini_next(struct config_ini *r, struct config_ini_item *it, char *err, size_t errlen)
{
	while (*r->p) {
		const char *eol = strchr(r->p, '\n');
		size_t n = eol ? (size_t)(eol - r->p) : strlen(r->p);
		char *s, *c;

		r->line++;
		if (n >= sizeof(r->buf))
			return bkd_fail(err, errlen, "line %d: longer than %d characters", r->line,
					LINE_MAX_LEN - 1);
		memcpy(r->buf, r->p, n);
		r->buf[n] = '\0';
		r->p += n + (eol ? 1 : 0);

		/* ';' and '#' start a comment anywhere: no value needs them. */
		c = strpbrk(r->buf, ";#");
		if (c)
			*c = '\0';
		s = trim(r->buf);
		if (*s == '\0')
			continue;
		return *s == '[' ? read_section(r, s, it, err, errlen) : read_pair(r, s, it, err, errlen);
	}
	return 0;
}
