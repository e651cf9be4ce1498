"""Cells grouped into time-step clusters, and the right-hand side restricted to one cluster.

Cluster k (0: finest) steps with dt_k = rate^k dt_0. A cell's cluster is the largest k whose
step its own stability limit allows (:func:`~fenics_rockfrac.dgsystem.stability_limit` with
the cell's inscribed diameter and its own c_d), then lowered until facet neighbours differ by
at most one cluster (so that a cluster only meets the next finer and the next coarser one)
and until the two cells of every interface facet share one cluster (the finer of the two:
the facet's interface term is one DOLFINx integral over both its cells). Everything is
decided per cell from global data (geometry, material) and the min-plus smoothing has a
unique fixed point, so the clusters do not depend on the partition.

A :class:`Cluster` holds its cells, the interior facets that touch them with their facet
modes (:meth:`~fenics_rockfrac.kernels.BulkOperator.apply_subset`), its halos and the
DOLFINx-assembled terms of :class:`~fenics_rockfrac.dgsystem.DGSystem` (boundary parts,
sources, user terms, interfaces) as forms whose integration domains are the cluster's cells
and boundary facets (compiled once per mesh; a cluster without any such facet or cell
assembles nothing; the interface terms go with the one cluster that holds every interface
cell). :mod:`.lts_stage` evaluates a cluster's stages.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from fenics_rockfrac.domain import FREE_TAG, IFACE_TAG, Domain
from fenics_rockfrac.errors import SetupError
from fenics_rockfrac.formcache import record, replay
from fenics_rockfrac.kernels.bulk import FLUX0, FLUX1, FLUX_NEG, FULL0, FULL1

if TYPE_CHECKING:
    from fenics_rockfrac.dgsystem import DGSystem, RateForms
    from fenics_rockfrac.interface_set import InterfaceForms

__all__ = ["Cluster", "ClusterForms", "assign_clusters", "build_clusters", "cell_limits",
           "interface_rows"]

EVERY_TAG = 999  # the cluster's whole boundary: ds integrals without a subdomain id


def cell_limits(domain: Domain, degree: int, rk_order: int) -> np.ndarray:
    """Each local cell's own explicit step limit (owned then ghost cells)."""
    from fenics_rockfrac.dgsystem import stability_limit

    c_d = np.sqrt((domain.cell_lam + 2 * domain.cell_mu) / domain.cell_rho)
    return np.asarray(stability_limit(domain.cell_size, c_d, degree, rk_order))  # type: ignore[arg-type]


def _scatter_cells(domain: Domain, values: np.ndarray) -> np.ndarray:
    """Owners' values of a per-cell array on the ghost cells."""
    if domain.comm.size == 1:
        return values
    Q = fem.functionspace(domain.msh, ("DG", 0))
    f = fem.Function(Q)
    dof = Q.dofmap.list[: values.size, 0]
    f.x.array[dof] = values
    f.x.scatter_forward()
    return np.asarray(f.x.array[dof], dtype=values.dtype)


def _smooth(domain: Domain, level: np.ndarray, fc: np.ndarray) -> np.ndarray:
    """Lower levels until facet neighbours differ by at most one (min-plus fixed point)."""
    while True:
        new = level.copy()
        np.minimum.at(new, fc[:, 0], level[fc[:, 1]] + 1)
        np.minimum.at(new, fc[:, 1], level[fc[:, 0]] + 1)
        new = _scatter_cells(domain, new)
        changed = domain.comm.allreduce(int(np.any(new != level)), op=MPI.MAX)
        level = new
        if not changed:
            return level


def interface_rows(domain: Domain) -> np.ndarray:
    """The interface facets' integration entities (cell+, lf+, cell-, lf-), (n, 4)."""
    if domain.dS_data is None:
        return np.zeros((0, 4), dtype=np.int32)
    return dict(domain.dS_data)[IFACE_TAG].reshape(-1, 4)


def _interface_pairs(domain: Domain) -> np.ndarray:
    """The two local cells of every local interface facet that has both (n, 2)."""
    if domain.interfaces is None:
        return np.zeros((0, 2), dtype=np.int64)
    f2c = domain.msh.topology.connectivity(1, 2)
    f = np.asarray(domain.interfaces.all_facets, dtype=np.int64)
    off, links = f2c.offsets, f2c.array
    f = f[off[f + 1] - off[f] == 2]
    return np.column_stack([links[off[f]], links[off[f] + 1]]).astype(np.int64)


def assign_clusters(domain: Domain, fc: np.ndarray, allowed: np.ndarray, dt: float,
                    rate: int) -> tuple[np.ndarray, int]:
    """Cluster index per local cell for a coarsest step dt.

    A cell whose own stable step is ``allowed`` goes ``ceil(log_rate(dt / allowed))`` clusters
    below the coarsest (0 when allowed >= dt), so that its step dt / rate^depth never exceeds
    its limit; then facet neighbours (``fc``: the bulk kernel's interior facets) are made to
    differ by at most one cluster and the two cells of every interface facet are put into
    the finer one's cluster (both only refine: a min-plus fixed point, reached by
    alternating the two). Cluster k steps with dt / rate^(top - k), top the largest depth.

    Returns:
        The level per local cell and the number of clusters top + 1.
    """
    comm = domain.comm
    depth = np.ceil(np.log(np.maximum(dt / allowed, 1.0)) / math.log(rate) - 1e-9)
    depth = np.maximum(depth, 0).astype(np.int64)
    top = comm.allreduce(int(depth[: domain.num_cells_owned].max(initial=0)), op=MPI.MAX)
    level = _smooth(domain, top - depth, fc)
    pairs = _interface_pairs(domain)
    while True:  # an interface facet's cells in one cluster (its term is one integral)
        lo = np.minimum(level[pairs[:, 0]], level[pairs[:, 1]])
        changed = bool(np.any(level[pairs[:, 0]] != lo) or np.any(level[pairs[:, 1]] != lo))
        if not comm.allreduce(changed, op=MPI.LOR):
            break
        np.minimum.at(level, pairs[:, 0], lo)
        np.minimum.at(level, pairs[:, 1], lo)
        level = _smooth(domain, _scatter_cells(domain, level), fc)
    return level, top + 1


# --- forms restricted to a cluster ----------------------------------------------------------
@dataclass
class ClusterForms:
    """The DOLFINx forms of one cluster (None: nothing to assemble there on any rank).

    Attributes:
        L: Boundary, source, user and interface terms of the residual on the cluster.
        rates: Work, radiated and user-dissipation power forms on the cluster.
        interface: The point-value and rate forms of the cluster's interface facets (None:
            it has none on any rank).
    """

    L: fem.Form | None
    rates: RateForms
    interface: InterfaceForms | None = None


def _kept(integrals: list[tuple[str, Any]], counts: dict[Any, int],
          has_interface: bool) -> tuple[bool, ...]:
    """Which integrals (type, subdomain id) of a form a cluster keeps.

    Its dx (on the cluster's cells), ds per tag and the interface dS, each where its domain
    is not empty on all ranks (``counts`` per cell or facet tag; ``has_interface``: the
    cluster has interface facets).
    """
    out = []
    for typ, sid in integrals:
        if typ == "cell":
            if sid not in ("everywhere", "otherwise"):
                raise SetupError(f"numerics.lts: a cell integral on subdomain {sid!r} cannot be "
                                 "restricted to the clusters")
            out.append(counts["cells"] > 0)
        elif typ == "exterior_facet":
            out.append(counts.get(EVERY_TAG if sid in ("everywhere", "otherwise") else sid,
                                  0) > 0)
        elif typ == "interior_facet" and sid == IFACE_TAG:
            out.append(has_interface)
        else:
            raise SetupError("numerics.lts: user terms on interior facets (dS) are not "
                             "supported with local time stepping (their facets would belong "
                             "to two clusters); use numerics.lts = false")
    return tuple(out)


def _restrict(form: Any, kept: tuple[bool, ...], cell_data: list[Any], facet_data: list[Any],
              iface_data: list[Any] | None) -> Any:
    """The UFL form on a cluster: its ``kept`` integrals (:func:`_kept`) on its entities.

    Its dx on cell_data, ds on facet_data, the interface dS on iface_data.
    """
    out = []
    for itg, keep in zip(form.integrals(), kept, strict=True):
        if not keep:
            continue
        typ, sid = itg.integral_type(), itg.subdomain_id()
        if typ == "cell":
            out.append(itg.reconstruct(subdomain_id=1, subdomain_data=cell_data))
        elif typ == "exterior_facet":
            sid = EVERY_TAG if sid in ("everywhere", "otherwise") else sid
            out.append(itg.reconstruct(subdomain_id=sid, subdomain_data=facet_data))
        else:
            out.append(itg.reconstruct(subdomain_data=iface_data))
    return ufl.Form(out)


def _boundary_data(domain: Domain, owned: np.ndarray) -> list[tuple[int, np.ndarray]]:
    """The cluster's boundary facets as (tag, (cell, local facet) pairs) per exterior tag.

    All of them again under EVERY_TAG (ds without a tag).
    """
    msh = domain.msh
    data, every = [], []
    for tag in [FREE_TAG] + [p.tag for p in domain.parts]:
        ent = domain.facet_tags.find(int(tag))
        pairs = np.asarray(fem.compute_integration_domains(
            fem.IntegralType.exterior_facet, msh.topology, ent)).reshape(-1, 2)
        pairs = pairs[owned[pairs[:, 0]]] if pairs.size else pairs
        data.append((int(tag), pairs.ravel().astype(np.int32)))
        every.append(pairs)
    both = np.concatenate(every)
    both = both[np.lexsort((both[:, 1], both[:, 0]))] if both.size else both
    data.append((EVERY_TAG, both.ravel().astype(np.int32)))
    return data


def cluster_forms(system: DGSystem, cells: np.ndarray, rows: np.ndarray | None) -> ClusterForms:
    """The system's DOLFINx-assembled terms and power forms on a cell cluster.

    Integration domains: the cluster's owned cells (dx), the boundary facets of those cells
    (ds, per boundary tag, and all of them for ds without a tag) and its interface facets
    ``rows`` (dS: integration entities; None when the cluster has none on any rank).
    Integrals over a part of the boundary that the cluster does not touch are dropped, and a
    form left empty on every rank is None, so a cluster away from loads, sources and
    interfaces assembles nothing.
    """
    from fenics_rockfrac.dgsystem import RateForms

    domain = system.domain
    owned = np.zeros(domain.num_cells_local, dtype=bool)
    owned[cells] = True
    facet_data = _boundary_data(domain, owned)
    local = np.array([cells.size] + [d.size // 2 for _, d in facet_data])
    glob = domain.comm.allreduce(local, op=MPI.SUM)
    counts: dict[Any, int] = {"cells": int(glob[0])}
    counts.update({tag: int(n) for (tag, _), n in zip(facet_data, glob[1:], strict=True)})
    cell_data = [(1, np.sort(cells).astype(np.int32))]
    iface_data = (None if rows is None else
                  [(IFACE_TAG, np.ascontiguousarray(rows, dtype=np.int32).ravel())])

    # a system that replayed its forms restricts them from recipes too (no UFL); the first
    # cluster form of each structure is built from UFL and recorded
    roles = {**system.roles(), "cluster.cells": cell_data, "cluster.facets": facet_data}
    if iface_data is not None:
        roles["cluster.iface"] = iface_data

    def restricted(name: str, which: Any, maps: Any = None) -> fem.Form | None:
        if name not in system.integrals:
            return None
        kept = _kept(system.integrals[name], counts, iface_data is not None)
        if not any(kept):
            return None
        key = ("cluster", name, kept, system.form_key)
        rec = system.cache.recipes(key)
        if rec is not None and (f := replay(rec, roles, maps)) is not None:
            system.cache.replays += 1
            return f
        r = _restrict(which(system.ufl_forms), kept, cell_data, facet_data, iface_data)
        f = system.cache.form(key, r, maps)
        if (rec := record(f, r, roles)) is not None:
            system.cache.keep(key, rec)
        return f

    maps = system.entity_maps if rows is not None else None
    rates = RateForms(work=restricted("work", lambda u: u.work),
                      radiated=restricted("radiated", lambda u: u.radiated),
                      dissipation=[(name, restricted(f"dissipation:{name}",
                                                     lambda u, k=k: u.dissipation[k][1]))
                                   for k, (name, _) in enumerate(system.rate_forms.dissipation)])
    itf = system.interfaces
    part = itf.part(rows) if rows is not None and itf is not None else None
    return ClusterForms(L=restricted("L", lambda u: u.L, maps), rates=rates, interface=part)


# --- one cluster ----------------------------------------------------------------------------
@dataclass
class Cluster:
    """The cells, facets and forms of one cluster (local indices; owned cells only).

    Attributes:
        k: Cluster index (0: finest).
        cells: Owned cells of the cluster.
        facets: Interior facets (indices into ``bulk.geo.fc``) with a side in the cluster.
        modes: Facet modes: whole term on the cluster's sides; on a facet to the next
            coarser cluster that side's numerical flux into the register (+); on a facet to
            the next finer cluster this side's own provisional flux out of it (-).
        halo_fine: Owned cells of cluster k - 1 next to a cell (owned or ghost) of k.
        halo_coarse: Owned cells of cluster k + 1 next to a cell of k.
        reflux: Owned cells of k next to a cell of k - 1 (the register's rows).
        forms: The cluster's DOLFINx forms.
        interfaces: Whether the cluster holds interface facets (on any rank).
    """

    k: int
    cells: np.ndarray
    facets: np.ndarray
    modes: np.ndarray
    halo_fine: np.ndarray
    halo_coarse: np.ndarray
    reflux: np.ndarray
    forms: ClusterForms | None = None
    interfaces: bool = False

    @property
    def has_rates(self) -> bool:
        """Whether the cluster has any energy rate to integrate."""
        assert self.forms is not None
        r = self.forms.rates
        return (self.interfaces or r.work is not None or r.radiated is not None
                or any(f is not None for _, f in r.dissipation))


def _facet_modes(level: np.ndarray, fc: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    l0, l1 = level[fc[:, 0]], level[fc[:, 1]]
    sel = np.flatnonzero((l0 == k) | (l1 == k))
    a, b = l0[sel], l1[sel]
    m = np.where(a == k, FULL0, 0) | np.where(b == k, FULL1, 0)
    m |= np.where((a == k) & (b > k), FLUX1, 0) | np.where((b == k) & (a > k), FLUX0, 0)
    m |= np.where((a == k) & (b < k), FLUX0 | FLUX_NEG, 0)
    m |= np.where((b == k) & (a < k), FLUX1 | FLUX_NEG, 0)
    return sel.astype(np.int64), m.astype(np.int32)


def build_clusters(system: DGSystem, level: np.ndarray, nk: int) -> list[Cluster]:
    """The nk clusters of a level assignment (level per local cell)."""
    assert system.bulk is not None
    domain = system.domain
    fc = system.bulk.geo.fc
    no = domain.num_cells_owned
    rows = interface_rows(domain)
    row_level = level[rows[:, 0]]  # = level[rows[:, 2]] (assign_clusters)
    counts = domain.comm.allreduce(np.bincount(row_level, minlength=nk)[:nk], op=MPI.SUM)
    out = []
    for k in range(nk):
        cells = np.flatnonzero(level[:no] == k).astype(np.int64)
        facets, modes = _facet_modes(level, fc, k)

        def near(j: int, k: int = k) -> np.ndarray:
            """Owned cells of cluster j with a facet neighbour in cluster k."""
            hit = np.zeros(level.size, dtype=bool)
            for s in (0, 1):
                m = (level[fc[:, s]] == k) & (level[fc[:, 1 - s]] == j)
                hit[fc[m, 1 - s]] = True
            return np.flatnonzero(hit[:no]).astype(np.int64)

        cl = Cluster(k, cells, facets, modes, near(k - 1), near(k + 1),
                     near(k, k - 1) if k > 0 else np.zeros(0, np.int64),
                     interfaces=bool(counts[k] > 0))
        if nk == 1:  # one cluster: the system's own forms, so that it is plain DG-RK
            itf = system.interfaces
            cl.forms = ClusterForms(L=system.L, rates=system.rate_forms,
                                    interface=itf.forms if itf is not None else None)
        else:
            cl.forms = cluster_forms(system, cells, rows[row_level == k] if cl.interfaces
                                     else None)
        out.append(cl)
    return out
