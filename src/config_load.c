/* SPDX-License-Identifier: MIT */
/*
 * config_load.c - the configuration from its file: the file read
 * (config_parse() on its text), then the DBC its [inputs] names, read and
 * resolved (config_resolve_inputs()). The configuration's only I/O.
 */
#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "bucketd/config.h"
#include "bucketd/dbcfile.h"
#include "bucketd/errmsg.h"

/* Largest file config_load() reads: a real one is ~2 KiB. */
#define FILE_MAX_LEN (64 * 1024)

/* The DBC of [inputs], relative to the configuration file's directory,
 * read and resolved. The parsed database lives only while the
 * configuration loads: only the copied signals stay. */
static int load_inputs_dbc(const char *path, struct bkd_config *cfg, char *err, size_t errlen)
{
	struct bkd_dbc db = { .msg = NULL };
	int rc;
	const char *slash = strrchr(path, '/');
	char file[2 * BKD_PATH_MAX];
	char why[BKD_ERR_MAX];
	int dir = slash ? (int)(slash - path) : 0;

	if (cfg->inputs.dbc[0] == '/' || !slash)
		snprintf(file, sizeof(file), "%s", cfg->inputs.dbc);
	else if (snprintf(file, sizeof(file), "%.*s/%s", dir, path, cfg->inputs.dbc) >=
		 (int)sizeof(file))
		return bkd_fail(err, errlen, "line %d: [inputs] dbc: path too long",
				cfg->inputs.dbc_line);
	if (dbc_load(file, &db, why, sizeof(why)))
		rc = bkd_fail(err, errlen, "line %d: [inputs] dbc: %s", cfg->inputs.dbc_line, why);
	else
		rc = config_resolve_inputs(cfg, &db, err, errlen);
	dbc_free(&db);
	return rc;
}

int config_load(const char *path, struct bkd_config *cfg, char *err, size_t errlen)
{
	char buf[FILE_MAX_LEN + 1];
	char inner[BKD_ERR_MAX];
	size_t n;
	FILE *f;

	f = fopen(path, "r");
	if (!f) {
		bkd_fail(err, errlen, "%s: %s", path, strerror(errno));
		return -1;
	}
	n = fread(buf, 1, sizeof(buf), f);
	if (ferror(f)) {
		bkd_fail(err, errlen, "%s: read error", path);
		fclose(f);
		return -1;
	}
	fclose(f);
	if (n > FILE_MAX_LEN) {
		bkd_fail(err, errlen, "%s: larger than %d bytes", path, FILE_MAX_LEN);
		return -1;
	}
	buf[n] = '\0';
	if (strlen(buf) != n) {
		bkd_fail(err, errlen, "%s: contains a NUL byte", path);
		return -1;
	}
	if (config_parse(buf, cfg, inner, sizeof(inner)) ||
	    (cfg->inputs.present && load_inputs_dbc(path, cfg, inner, sizeof(inner)))) {
		bkd_fail(err, errlen, "%s: %s", path, inner);
		return -1;
	}
	return 0;
}
