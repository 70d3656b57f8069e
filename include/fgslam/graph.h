/*
 * fgs_graph: the pose graph over keyframes and its relaxation.
 *
 * Nodes are the keyframe poses, oldest first, in arrays in the caller's
 * buffer (fgs_graph_nodes_bytes(capacity), 44 bytes a node); node 0 is held
 * fixed: it anchors the map frame. Two kinds of
 * constraint: the chain (each node relative to the one before, as the
 * registration measured it) and loop edges (a node relative to a much older
 * one, from a verified loop closure).
 *
 * Correcting a loop is two steps: fgs_graph_distribute spreads the loop's
 * error along the chain between its two nodes (rotation first, then
 * translation, in proportion to the path length) — exact for one loop; then
 * fgs_graph_sweep runs Gauss-Seidel sweeps that move each node to the
 * weighted mean of what its constraints predict (angles, then positions, as
 * in Duckett, Marsland and Shapiro's relaxation), which reconciles several
 * (nested) loops. A sweep is O(nodes + edges) and allocates nothing: the
 * caller runs as many per step as its time allows.
 */
#ifndef FGS_GRAPH_H
#define FGS_GRAPH_H

#include "common.h"

typedef struct fgs_graph_edge {
    uint32_t a, b;     /* node ids (keyframe ids), a < b */
    fgs_pose z;        /* pose of b in a's frame */
    fgs_real weight;   /* relative to a chain constraint (1) */
    uint32_t ia, ib;   /* node indices, set by fgs_graph_resolve (FGS_GRAPH_NONE: not loaded) */
} fgs_graph_edge;

#define FGS_GRAPH_NONE UINT32_MAX

typedef struct fgs_graph {
    fgs_graph_edge edge[FGS_GRAPH_MAX_EDGES];
    uint16_t count;
    uint16_t adj[2 * FGS_GRAPH_MAX_EDGES]; /* edge indices by node (fgs_graph_resolve) */
} fgs_graph;

/* Work arrays for one relaxation, in the caller's buffer, filled by the
 * caller (node 0 oldest; ids strictly increasing). */
typedef struct fgs_graph_nodes {
    fgs_pose *pose;      /* estimates */
    fgs_pose *chain;     /* chain[i]: node i in node i-1's frame, as measured */
    fgs_real *path_m;    /* path length from node 0 */
    uint32_t *id;        /* keyframe id of each node */
    uint32_t *adj_start; /* count + 1 offsets into fgs_graph.adj */
    uint32_t capacity;
    uint32_t count;
} fgs_graph_nodes;

FGS_API void fgs_graph_init(fgs_graph *g);
/* FGS_ERR_FULL when the edge capacity is used up (the oldest edge is then
 * dropped to make room, so the newest loop always counts). */
FGS_API fgs_result fgs_graph_add(fgs_graph *g, uint32_t a, uint32_t b, const fgs_pose *z, fgs_real weight);
/* Node id `removed` is gone; its edges move to node `successor` (the next
 * one along the chain), rel = successor in removed's frame. An edge that
 * would join a node to itself is dropped. */
FGS_API void fgs_graph_reanchor(fgs_graph *g, uint32_t removed, uint32_t successor, const fgs_pose *rel);
/* Bytes of caller storage for `capacity` nodes. */
FGS_API size_t fgs_graph_nodes_bytes(uint32_t capacity);
FGS_API fgs_result fgs_graph_nodes_init(fgs_graph_nodes *n, void *buf, size_t bytes, uint32_t capacity);
/* Index of node `id`, FGS_GRAPH_NONE if not loaded (binary search). */
FGS_API uint32_t fgs_graph_node(const fgs_graph_nodes *n, uint32_t id);
/* After the nodes are filled: each edge's node indices and the adjacency
 * the sweep walks (O(nodes + edges log nodes)). */
FGS_API void fgs_graph_resolve(fgs_graph_nodes *n, fgs_graph *g);
/* Moves nodes (ia, ib] so that node ib lands on target, spreading the
 * rotation and then the translation along the path. */
FGS_API void fgs_graph_distribute(fgs_graph_nodes *n, uint32_t ia, uint32_t ib, const fgs_pose *target);
/* One Gauss-Seidel sweep over all nodes but node 0, O(nodes + edges), after
 * fgs_graph_resolve. Returns the largest position change (m) so the caller
 * can stop once it is small. */
FGS_API fgs_real fgs_graph_sweep(fgs_graph_nodes *n, const fgs_graph *g);

#endif /* FGS_GRAPH_H */
