/*
 * cli_parse.h: the command-line parser and number parsers that every
 * example program shares, so that all of them read options the same way
 * and print --help and --version the same way. Included by examples only;
 * everything here is static.
 *
 * An option is a row of a table (cli_option): its spelling ("-o",
 * "--sampler", or Radiance's "-vp"), an optional second spelling, how
 * many values follow it (0..3), the values' names and a help text that
 * says what it does and its default. cli_next walks argv and returns one
 * option, or a positional argument, at a time; it accepts "--name VALUE",
 * "--name=VALUE" (one value), "--" (the rest is positional) and takes
 * values verbatim, so "-vd 0 -1 0" and "--elements -1" reach the program,
 * which checks them. --help and --version print from the same table.
 *
 * SPDX-License-Identifier: MIT
 */
#ifndef QMCGI_EXAMPLES_CLI_PARSE_H
#define QMCGI_EXAMPLES_CLI_PARSE_H

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <qmcgi/common.h>

/* Not every program uses every helper. */
#if defined(__GNUC__) || defined(__clang__)
#define CLI_STATIC static __attribute__((unused))
#else
#define CLI_STATIC static
#endif

/* A finite double filling all of s: 1 and *out, else 0. */
CLI_STATIC int parse_double(const char *s, double *out)
{
    if (!s)
        return 0;
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || end == s || *end || !isfinite(v))
        return 0;
    *out = v;
    return 1;
}

/* A decimal unsigned integer filling all of s (no sign, no space): 1 and
 * *out, else 0 (also when it does not fit in 64 bits). */
CLI_STATIC int parse_uint(const char *s, unsigned long long *out)
{
    if (!s || *s < '0' || *s > '9')
        return 0;
    char *end;
    errno = 0;
    unsigned long long v = strtoull(s, &end, 10);
    if (errno || *end)
        return 0;
    *out = v;
    return 1;
}

/* One option of a program. */
typedef struct cli_option {
    int id;              /* returned by cli_next; > 0                     */
    const char *name;    /* "-o", "--sampler", "-vp"                       */
    const char *alias;   /* a second spelling ("-h"), or NULL              */
    int nargs;           /* values that follow, 0..3                       */
    const char *metavar; /* their names for --help ("X Y Z"), or NULL      */
    const char *help;    /* meaning, valid values and default              */
} cli_option;

enum {
    CLI_END = 0,         /* no more arguments                              */
    CLI_POSITIONAL = -1, /* vals[0] is a positional argument               */
    CLI_ERROR = -2       /* reported on stderr                             */
};

typedef struct cli_parser {
    int argc;
    char **argv;
    int i;         /* next argument                                       */
    int dashdash;  /* after "--": all positional                          */
    const char *prog;
    const cli_option *opts;
    size_t count;
    char inline_value[4096]; /* the VALUE of --name=VALUE                 */
} cli_parser;

CLI_STATIC void cli_init(cli_parser *p, int argc, char **argv, const char *prog,
                     const cli_option *opts, size_t count)
{
    memset(p, 0, sizeof *p);
    p->argc = argc;
    p->argv = argv;
    p->i = 1;
    p->prog = prog;
    p->opts = opts;
    p->count = count;
}

/* The next option's id with its values in vals[0 .. nargs-1] (pointers
 * into argv, or to the parser's copy of an inline value), CLI_POSITIONAL,
 * CLI_END, or CLI_ERROR after a message naming the option. *opt_out (may
 * be NULL) gets the option's row. */
CLI_STATIC int cli_next(cli_parser *p, const char **vals,
                    const cli_option **opt_out)
{
    if (opt_out)
        *opt_out = NULL;
    if (p->i >= p->argc)
        return CLI_END;
    const char *a = p->argv[p->i++];
    if (p->dashdash || a[0] != '-' || a[1] == '\0') {
        vals[0] = a;
        return CLI_POSITIONAL;
    }
    if (!strcmp(a, "--")) {
        p->dashdash = 1;
        return cli_next(p, vals, opt_out);
    }
    const char *eq = strncmp(a, "--", 2) == 0 ? strchr(a, '=') : NULL;
    size_t len = eq ? (size_t)(eq - a) : strlen(a);
    for (size_t k = 0; k < p->count; k++) {
        const cli_option *o = &p->opts[k];
        int hit = (strlen(o->name) == len && !strncmp(o->name, a, len)) ||
                  (o->alias && strlen(o->alias) == len &&
                   !strncmp(o->alias, a, len));
        if (!hit)
            continue;
        if (opt_out)
            *opt_out = o;
        if (eq) {
            if (o->nargs != 1) {
                fprintf(stderr, "%s: option %s takes %s\n", p->prog, o->name,
                        o->nargs ? "its values as separate arguments"
                                 : "no value");
                return CLI_ERROR;
            }
            snprintf(p->inline_value, sizeof p->inline_value, "%s", eq + 1);
            vals[0] = p->inline_value;
            return o->id;
        }
        if (p->i + o->nargs > p->argc) {
            fprintf(stderr, "%s: option %s needs %s%s\n", p->prog, o->name,
                    o->nargs > 1 ? "the values " : "a value ",
                    o->metavar ? o->metavar : "");
            return CLI_ERROR;
        }
        for (int j = 0; j < o->nargs; j++)
            vals[j] = p->argv[p->i++];
        return o->id;
    }
    fprintf(stderr, "%s: unknown option '%.*s' (%s --help lists them)\n",
            p->prog, (int)len, a, p->prog);
    return CLI_ERROR;
}

/* Print text from column `col`, wrapped at 79 columns, every line after
 * the first indented to `indent`. */
CLI_STATIC void cli_wrap(FILE *f, const char *text, int col, int indent)
{
    const char *s = text;
    while (*s) {
        const char *w = s;
        while (*w && *w != ' ' && *w != '\n')
            w++;
        int n = (int)(w - s);
        if (col > indent && col + 1 + n > 79) {
            fprintf(f, "\n%*s", indent, "");
            col = indent;
        } else if (col > indent) {
            fputc(' ', f);
            col++;
        }
        fprintf(f, "%.*s", n, s);
        col += n;
        s = w;
        if (*s == '\n') {
            fprintf(f, "\n%*s", indent, "");
            col = indent;
            s++;
        }
        while (*s == ' ')
            s++;
    }
    fputc('\n', f);
}

/* --help: the synopsis, a paragraph, every option of the table with its
 * meaning and default, then a closing paragraph (may be NULL). */
CLI_STATIC void cli_help(FILE *f, const char *prog, const char *synopsis,
                     const char *about, const cli_option *opts, size_t count,
                     const char *footer)
{
    fprintf(f, "Usage: %s %s\n", prog, synopsis);
    if (about) {
        fputc('\n', f);
        cli_wrap(f, about, 0, 0);
    }
    fputs("\nOptions:\n", f);
    for (size_t k = 0; k < count; k++) {
        const cli_option *o = &opts[k];
        /* the one-letter spelling first: "  -o, --output FILE" */
        const char *first = o->name, *second = o->alias;
        if (second && strlen(second) == 2 && strlen(first) > 2) {
            first = o->alias;
            second = o->name;
        }
        char head[96];
        snprintf(head, sizeof head, "  %s%s%s%s%s", first, second ? ", " : "",
                 second ? second : "", o->metavar ? " " : "",
                 o->metavar ? o->metavar : "");
        fputs(head, f);
        int col = (int)strlen(head);
        if (col >= 26) {
            fprintf(f, "\n%*s", 26, "");
            col = 26;
        } else {
            fprintf(f, "%*s", 26 - col, "");
            col = 26;
        }
        /* cli_wrap adds a space before the first word when col > indent */
        cli_wrap(f, o->help, col, 26);
    }
    if (footer) {
        fputc('\n', f);
        cli_wrap(f, footer, 0, 0);
    }
    fprintf(f, "\nReport bugs at the libqmcgi issue tracker. libqmcgi %s.\n",
            qmc_version_string());
}

/* --version: the program's and the library's version (they are built
 * together, but the library is a shared object that may be replaced). */
CLI_STATIC void cli_version(FILE *f, const char *prog)
{
    fprintf(f, "%s (libqmcgi) %s\nlibrary %s, headers %s\n", prog,
            QMC_VERSION_STRING, qmc_version_string(), QMC_VERSION_STRING);
}

/* The message of a bad value: "prog: -vh 0: must be in (0, 180)". */
CLI_STATIC void cli_bad_value(const char *prog, const cli_option *o,
                          const char **vals, const char *why)
{
    fprintf(stderr, "%s: %s", prog, o ? o->name : "?");
    for (int j = 0; o && j < o->nargs; j++)
        fprintf(stderr, " %s", vals[j]);
    fprintf(stderr, ": %s\n", why);
}

/* ---- the unit of a scene file (--unit, --scale) ------------------------- */

/* OBJ and PLY have no unit; qmc_scene_options.scale is the metres per
 * unit of the file. The programs that read scenes take it as a unit name
 * or as a number, with the same words. */
#define CLI_UNIT_METAVAR "m|cm|mm|in|ft"
#define CLI_UNIT_HELP                                                         \
    "the unit of an OBJ or PLY scene's coordinates: metres (default), "      \
    "centimetres, millimetres, inches or feet; the scene is scaled to "      \
    "metres as it is read (not with --scale; MGF scenes are in metres)"
#define CLI_SCALE_HELP                                                        \
    "metres per unit of an OBJ or PLY scene's coordinates, a finite "        \
    "number > 0 (default 1; not with --unit). Every length on the command " \
    "line (-vp, --elements) and the printed view are in metres of the "      \
    "scaled scene"

/* s ends in ext (lower case), in any letter case, as qmc_scene_load
 * reads names (the library's own test is private). */
CLI_STATIC int cli_ends_with_ci(const char *s, const char *ext)
{
    size_t n = strlen(s), m = strlen(ext);
    if (n < m)
        return 0;
    for (s += n - m; *ext; s++, ext++)
        if (tolower((unsigned char)*s) != *ext)
            return 0;
    return 1;
}

/* The scale of a scene file as the command line gave it. */
typedef struct cli_scale {
    double scale;            /* metres per unit of the file (default 1)  */
    const cli_option *given; /* --unit or --scale, or NULL: neither      */
    char text[32];           /* its value as given, for messages         */
} cli_scale;

/* The value v of --unit (is_unit) or --scale (option o) into *sc. NULL
 * on success, else why not, for cli_bad_value. */
CLI_STATIC const char *cli_scene_scale(int is_unit, const char *v,
                                       const cli_option *o, cli_scale *sc)
{
    static const struct {
        const char *name;
        double metres;
    } units[] = {{"m", 1.0},     {"cm", 0.01},    {"mm", 0.001},
                 {"in", 0.0254}, {"ft", 0.3048}};
    if (sc->given && sc->given != o)
        return is_unit ? "cannot be given with --scale"
                       : "cannot be given with --unit";
    sc->given = o;
    snprintf(sc->text, sizeof sc->text, "%s", v);
    if (!is_unit) {
        double d;
        if (!parse_double(v, &d) || !(d > 0))
            return "must be metres per unit of the file, a finite number > 0";
        sc->scale = d;
        return NULL;
    }
    for (size_t k = 0; k < sizeof units / sizeof units[0]; k++)
        if (!strcmp(v, units[k].name)) {
            sc->scale = units[k].metres;
            return NULL;
        }
    return "must be m, cm, mm, in or ft";
}

/* A scale other than 1 goes with OBJ and PLY scenes only. 1 if *sc may
 * go with `scene`, else 0 after a message naming the option. */
CLI_STATIC int cli_check_scene_scale(const char *prog, const cli_scale *sc,
                                     const char *scene)
{
    if (!sc->given || sc->scale == 1.0 || cli_ends_with_ci(scene, ".obj") ||
        cli_ends_with_ci(scene, ".ply"))
        return 1;
    fprintf(stderr, "%s: %s %s: only an OBJ or PLY scene has a unit to set; "
                    "%s is in metres\n",
            prog, sc->given->name, sc->text, scene);
    return 0;
}

#endif
