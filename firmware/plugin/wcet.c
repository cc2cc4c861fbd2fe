/*
 * wcet.c: a QEMU TCG plugin that counts the guest instructions executed
 * between two marker functions, per window, with a per-address histogram.
 *
 * A window opens when the first instruction of the start marker executes and
 * closes when the first instruction of the end marker executes: it counts the
 * start marker's body, the measured code and the call of the end marker.
 * Windows are numbered in order from 0.
 *
 * Arguments (-plugin ./libwcet.so,start=0x..,end=0x..,out=FILE):
 *   start, end  addresses of the markers (Thumb bit ignored)
 *   out         the report: "window <i> insns <n>" lines, then for each of
 *               the first MAX_HIST windows "hist <i> <addr> <count> <taken>",
 *               where <taken> counts executions after which control did not
 *               fall through to the next instruction (a taken branch).
 *
 * Debian's QEMU 7.2 supports -plugin but ships no qemu-plugin.h, so the few
 * declarations used are written out below, as in QEMU 7.2's
 * include/qemu/qemu-plugin.h (plugin API version 1). Single vCPU only.
 *
 * Build: gcc -O2 -shared -fPIC -o libwcet.so wcet.c
 */
#include <inttypes.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- the subset of QEMU 7.2's plugin API that this plugin uses ---- */
typedef uint64_t qemu_plugin_id_t;
typedef struct qemu_info_t qemu_info_t; /* only passed through */
struct qemu_plugin_tb;
struct qemu_plugin_insn;
enum qemu_plugin_cb_flags {
    QEMU_PLUGIN_CB_NO_REGS,
    QEMU_PLUGIN_CB_R_REGS,
    QEMU_PLUGIN_CB_RW_REGS,
};
typedef void (*qemu_plugin_vcpu_tb_trans_cb_t)(qemu_plugin_id_t id, struct qemu_plugin_tb *tb);
typedef void (*qemu_plugin_vcpu_udata_cb_t)(unsigned int vcpu_index, void *userdata);
typedef void (*qemu_plugin_udata_cb_t)(qemu_plugin_id_t id, void *userdata);

void qemu_plugin_register_vcpu_tb_trans_cb(qemu_plugin_id_t id, qemu_plugin_vcpu_tb_trans_cb_t cb);
size_t qemu_plugin_tb_n_insns(const struct qemu_plugin_tb *tb);
struct qemu_plugin_insn *qemu_plugin_tb_get_insn(const struct qemu_plugin_tb *tb, size_t idx);
uint64_t qemu_plugin_insn_vaddr(const struct qemu_plugin_insn *insn);
size_t qemu_plugin_insn_size(const struct qemu_plugin_insn *insn);
void qemu_plugin_register_vcpu_insn_exec_cb(struct qemu_plugin_insn *insn,
                                            qemu_plugin_vcpu_udata_cb_t cb,
                                            enum qemu_plugin_cb_flags flags, void *userdata);
void qemu_plugin_register_atexit_cb(qemu_plugin_id_t id, qemu_plugin_udata_cb_t cb, void *userdata);
void qemu_plugin_outs(const char *string);

#define QEMU_PLUGIN_EXPORT __attribute__((visibility("default")))
QEMU_PLUGIN_EXPORT int qemu_plugin_version = 1;
/* ---- end of the API subset ---- */

#define MAX_WINDOWS 1024      /* windows counted */
#define MAX_HIST 512          /* windows with a histogram: all of the replay's */
#define CODE_LIMIT 0x00400000 /* ZBT SSRAM1: where the image runs */
#define MAX_SLOTS 32768       /* distinct instruction addresses */

struct insn {
    uint32_t vaddr;
    uint32_t size;
    uint32_t slot;
};

static uint64_t start_addr = UINT64_MAX, end_addr = UINT64_MAX;
static const char *out_path = "wcet.out";

static struct insn **by_addr;     /* CODE_LIMIT / 2 entries */
static struct insn *slots;        /* MAX_SLOTS */
static uint32_t n_slots;
static uint32_t *counts, *taken;  /* MAX_HIST × MAX_SLOTS each */
static uint64_t totals[MAX_WINDOWS];
static int window = -1;           /* open window, or -1 */
static int n_windows;
static const struct insn *previous;
static int previous_window = -1;

static void on_exec(unsigned int vcpu, void *userdata)
{
    const struct insn *in = userdata;
    (void)vcpu;
    /* The previous instruction was a taken branch if control did not fall through. */
    if (previous && previous_window >= 0 && previous_window < MAX_HIST &&
        in->vaddr != previous->vaddr + previous->size) {
        taken[(size_t)previous_window * MAX_SLOTS + previous->slot]++;
    }
    if (in->vaddr == start_addr && window < 0 && n_windows < MAX_WINDOWS) {
        window = n_windows++;
    } else if (in->vaddr == end_addr && window >= 0) {
        window = -1;
    }
    if (window >= 0) {
        totals[window]++;
        if (window < MAX_HIST) {
            counts[(size_t)window * MAX_SLOTS + in->slot]++;
        }
    }
    previous = in;
    previous_window = window;
}

static void on_translate(qemu_plugin_id_t id, struct qemu_plugin_tb *tb)
{
    (void)id;
    size_t n = qemu_plugin_tb_n_insns(tb);
    for (size_t i = 0; i < n; i++) {
        struct qemu_plugin_insn *insn = qemu_plugin_tb_get_insn(tb, i);
        uint64_t vaddr = qemu_plugin_insn_vaddr(insn);
        if (vaddr >= CODE_LIMIT) {
            continue; /* not the image: never inside a window */
        }
        struct insn **entry = &by_addr[vaddr / 2];
        if (!*entry) {
            if (n_slots == MAX_SLOTS) {
                qemu_plugin_outs("wcet: too many instruction addresses\n");
                exit(3);
            }
            struct insn *in = &slots[n_slots];
            in->vaddr = (uint32_t)vaddr;
            in->size = (uint32_t)qemu_plugin_insn_size(insn);
            in->slot = n_slots++;
            *entry = in;
        }
        qemu_plugin_register_vcpu_insn_exec_cb(insn, on_exec, QEMU_PLUGIN_CB_NO_REGS, *entry);
    }
}

static void report_at_exit(qemu_plugin_id_t id, void *userdata)
{
    (void)id;
    (void)userdata;
    FILE *f = fopen(out_path, "w");
    if (!f) {
        qemu_plugin_outs("wcet: cannot write the report\n");
        return;
    }
    fprintf(f, "windows %d\n", n_windows);
    for (int w = 0; w < n_windows; w++) {
        fprintf(f, "window %d insns %" PRIu64 "\n", w, totals[w]);
    }
    for (int w = 0; w < n_windows && w < MAX_HIST; w++) {
        for (uint32_t s = 0; s < n_slots; s++) {
            uint32_t c = counts[(size_t)w * MAX_SLOTS + s];
            uint32_t t = taken[(size_t)w * MAX_SLOTS + s];
            if (c || t) {
                fprintf(f, "hist %d 0x%08" PRIx32 " %" PRIu32 " %" PRIu32 "\n", w, slots[s].vaddr, c, t);
            }
        }
    }
    fclose(f);
}

QEMU_PLUGIN_EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info, int argc,
                                           char **argv)
{
    (void)info;
    for (int i = 0; i < argc; i++) {
        const char *arg = argv[i];
        if (strncmp(arg, "start=", 6) == 0) {
            start_addr = strtoull(arg + 6, NULL, 0) & ~1ull;
        } else if (strncmp(arg, "end=", 4) == 0) {
            end_addr = strtoull(arg + 4, NULL, 0) & ~1ull;
        } else if (strncmp(arg, "out=", 4) == 0) {
            out_path = arg + 4;
        } else {
            fprintf(stderr, "wcet: unknown argument %s\n", arg);
            return -1;
        }
    }
    if (start_addr == UINT64_MAX || end_addr == UINT64_MAX) {
        fprintf(stderr, "wcet: start= and end= are required\n");
        return -1;
    }
    by_addr = calloc(CODE_LIMIT / 2, sizeof *by_addr);
    slots = calloc(MAX_SLOTS, sizeof *slots);
    counts = calloc((size_t)MAX_HIST * MAX_SLOTS, sizeof *counts);
    taken = calloc((size_t)MAX_HIST * MAX_SLOTS, sizeof *taken);
    if (!by_addr || !slots || !counts || !taken) {
        fprintf(stderr, "wcet: out of memory\n");
        return -1;
    }
    qemu_plugin_register_vcpu_tb_trans_cb(id, on_translate);
    qemu_plugin_register_atexit_cb(id, report_at_exit, NULL);
    return 0;
}
