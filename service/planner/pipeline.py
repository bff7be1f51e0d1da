"""The whole planner: segmentation, then per object the adaptive K loop of Sect. 4.3.

For K = 1, 2, ..., ``params.k_max``: fit (K = 1 closed form; K >= 2 fuzzy or
standard EM per ``params.em_variant``), one rectangle per component (Eq. 21-22)
shaped to the gripper, the rules (the opening within the gripper's, read per
``params.width_rule``: by default the object's span between S(R)'s contacts plus
clearance; plates free of every object; S(R) > ``params.quality_threshold``);
stop at the first K with a proper rectangle. Beyond the paper: when no K gives one and
something else stands within the gripper's reach of the object (in clutter a neighbour
often blocks the one closing direction Eq. 21 picks; a lone object keeps the paper's), each fit's
rectangles are tried again turned about their centres (``rectangles.TURNS_RAD``), K
by K, with their own S(R) stream; they join the candidates only when one is proper,
so an object without one plans exactly as before. Only in the ``"contacts"`` reading,
whose width rule measures the object along the turned closing line (Eq. 21's width
does not). Beyond the paper too, a rectangle the image rules pass is posed and refused when
the palm would come down on something or when the part its plates can hold is thinner than the
gripper's closed gap (:func:`_pose_rules`); such a refusal also lets the turned rectangles be
tried. Each object has its own seeded streams, one for the fit and one for
the S(R) draws; S(R) is computed only where it can matter; an object is planned
on the band its fingers reach below its top. Grasps rank viable first, then across
objects as a clearing robot needs them (:mod:`.ranking`), then by S(R).
See docs/decisions.md, "Planner pipeline".
"""

from __future__ import annotations

import dataclasses
import time

import cv2
import numpy as np

from . import mixture as _mx
from . import obstacles as _obs
from . import pose as _pose
from . import quality as _q
from . import ranking as _ranking
from . import rectangles as _rect
from . import segment as _seg
from .objectview import ObjectView
from .types import (
    CameraIntrinsics,
    Candidate,
    FitTrace,
    Grasp,
    GripperSpec,
    ObjectTrace,
    PlannerInputError,
    PlannerParams,
    PlanResult,
    RGBDFrame,
    RuleFailure,
)

__all__ = ["plan"]

_HEIGHT_SCREEN_STEP = 8


def _validate(frame, intrinsics, gripper, params, background) -> None:
    for name, obj, typ in (
        ("frame", frame, RGBDFrame),
        ("intrinsics", intrinsics, CameraIntrinsics),
        ("gripper", gripper, GripperSpec),
        ("params", params, PlannerParams),
    ):
        if not isinstance(obj, typ):
            raise PlannerInputError(name, f"must be a {typ.__name__}, got {type(obj).__name__}")
    frame.check_matches(intrinsics)
    if background is not None:
        if not isinstance(background, RGBDFrame):
            raise PlannerInputError("background", f"must be an RGBDFrame, got {type(background).__name__}")
        if background.rgb.shape != frame.rgb.shape:
            raise PlannerInputError(
                "background", f"is {background.width}×{background.height} but the frame is {frame.width}×{frame.height}"
            )
    d = frame.depth_m
    # fast paths first (same outcome): the contiguous middle row, then an 8x8 grid, then every pixel
    if not np.any(d[d.shape[0] // 2] > 0) and not np.any(d[::8, ::8] > 0):  # NaN compares False
        if not np.any(d > 0):
            raise PlannerInputError(
                "depth_m", "has no valid pixel (all 0, negative or NaN); check the depth file and --depth-scale"
            )


def _score_fallback(
    candidates: list,
    obj_id: int,
    ref_depths: dict,
    view: ObjectView,
    intrinsics: CameraIntrinsics,
    gripper: GripperSpec,
    rng_q: np.random.Generator,
    params: PlannerParams,
    up,
) -> None:
    """No proper K for ``obj_id``: give S(R) to its candidates that a geometric rule left unscored (in place).

    Its grasps are then all non-viable and ranked by S(R); one batched call
    after the K loop, so the draws of the scores the loop made are unchanged.
    """
    todo = [
        j for j, c in enumerate(candidates) if c.object_id == obj_id and c.quality != c.quality and id(c) in ref_depths
    ]
    if not todo:
        return
    rects = [candidates[j].rect for j in todo]
    d_ats = [ref_depths[id(candidates[j])] for j in todo]
    if params.width_rule == "contacts":  # rule 1 from the contacts too, for the record (no widening: not viable)
        scores, spans = _q.quality_batch(rects, view, intrinsics, rng_q, params.n_pairs, d_ats, up, spans=True)
    else:
        scores = _q.quality_batch(rects, view, intrinsics, rng_q, params.n_pairs, d_ats, up)
        spans = [float("nan")] * len(todo)
    for j, s, d_at, span in zip(todo, scores, d_ats, spans):
        c = candidates[j]
        s = float(s)
        fails = c.failures
        wf = (
            None
            if span != span
            else _rect.width_failure(span + 2.0 * gripper.clearance_m, gripper, "the object's span plus clearance")
        )
        if wf is not None and not any(f.rule == "width" for f in fails):
            fails = (wf,) + fails
        if not s > params.quality_threshold:
            fails = fails + (
                RuleFailure(
                    "quality",
                    s,
                    params.quality_threshold,
                    f"S(R) = {s:.2f} is not above {params.quality_threshold:.2f}",
                ),
            )
        del ref_depths[id(c)]
        c = dataclasses.replace(c, quality=s, failures=fails)
        ref_depths[id(c)] = d_at
        candidates[j] = c


def _judge(
    rects_in: list, comps: list[int], k: int, obj_id: int, view, intrinsics, gripper, params, rng_q, up, tm
) -> list[tuple[Candidate, float | None]]:
    """The rules of Sect. 4.3 and S(R) for rectangles of one fit of one object: (candidate, its depth) each.

    S(R) only where it can matter (``params.score_all_candidates``), in one batched call,
    so the draws are those of the rectangles in order.
    """
    by_contacts = params.width_rule == "contacts"
    t0 = time.perf_counter()
    rects, d_ats, widths, fails_k = [], [], [], []
    for rect in rects_in:
        d_at = _rect.object_depth_at(rect, view)
        if d_at is not None:
            rect = _rect.fit_gripper(rect, d_at, view, intrinsics, gripper, widen=not by_contacts)
        width_m, _, fails = _rect.check_geometry(rect, d_at, view, intrinsics, gripper, not by_contacts)
        rects.append(rect)
        d_ats.append(d_at)
        widths.append(width_m)
        fails_k.append(fails)
    t1 = time.perf_counter()
    tm["rectangles"] += t1 - t0
    n = len(rects)
    need = [i for i in range(n) if d_ats[i] is not None and (not fails_k[i] or params.score_all_candidates)]
    scores = {}
    if need:
        args = ([rects[i] for i in need], view, intrinsics, rng_q, params.n_pairs, [d_ats[i] for i in need], up)
        if by_contacts:  # rule 1 from the contacts S(R) finds (rectangles.contact_width_rule)
            s_list, spans = _q.quality_batch(*args, spans=True)
            for i, span in zip(need, spans):
                d_at = d_ats[i]
                assert d_at is not None  # need: only rectangles with depth
                rect, extra = _rect.contact_width_rule(rects[i], span, d_at, view, intrinsics, gripper)
                if rect is not rects[i]:  # widened to the need
                    rects[i], widths[i] = rect, _rect.metric_width(rect, d_at, intrinsics)
                fails_k[i].extend(extra)
        else:
            s_list = _q.quality_batch(*args)
        scores = dict(zip(need, s_list))
    out = []
    for i in range(n):
        fails = fails_k[i]
        s = 0.0 if d_ats[i] is None else scores.get(i, float("nan"))
        if not s > params.quality_threshold and not (s != s):
            fails.append(
                RuleFailure(
                    "quality",
                    s,
                    params.quality_threshold,
                    f"S(R) = {s:.2f} is not above {params.quality_threshold:.2f}",
                )
            )
        out.append((Candidate(rects[i], s, k, comps[i], obj_id, widths[i], tuple(fails)), d_ats[i]))
    tm["quality"] += time.perf_counter() - t1
    return out


def _keep(judged, candidates: list, ref_depths: dict) -> bool:
    """Append judged candidates (and their depths) to the plan's; whether any is proper."""
    any_proper = False
    for c, d_at in judged:
        if d_at is not None:
            ref_depths[id(c)] = d_at
        candidates.append(c)
        any_proper |= c.proper
    return any_proper


def _with_surroundings(
    view, m, box, hgt, sup, depth, intrinsics, gripper, all_kept, plane
) -> tuple[ObjectView, _obs.PalmObstacles | None]:
    """``view`` with every raised surface as a plate obstacle and what is not the object between the
    plates as closing on two (``obstacles.surroundings``), and what the palm could come down on
    (``obstacles.palm_obstacles``); ``view`` itself and no palm obstacles without heights, when
    nothing around the object is raised, and for a lone object of the background path when no object
    was dropped for ``max_objects`` (``all_kept``): Eq. 3 already made everything raised an object,
    or a crumb under ``min_object_px``."""
    if hgt is None and (sup is None or (view.collide is m and all_kept)):
        return view, None  # background mode, alone: Eq. 3 made every raised surface an object (or a crumb)
    if box is None:
        x, y, w, h = cv2.boundingRect(m.view(np.uint8))
        box = (y, y + h, x, x + w)

    def heights(b):
        return _obs.heights_in_box(hgt, sup, depth, b)

    s = _obs.surroundings(m, view.collide, heights, depth, box, intrinsics, gripper)
    if s is None:
        return view, None
    palm = _obs.palm_obstacles(m, heights, depth, box, intrinsics, gripper, plane)
    return ObjectView(view.mask, depth, s[0], flat=view.flat, others=s[1]), palm


def _pose_rules(judged: list, view: ObjectView, intrinsics, gripper, plane, palm) -> tuple[list, bool]:
    """``judged`` with the rules that need a proper candidate's grasp pose (beyond the paper): a
    ``collision`` failure when the palm would come down on something (``obstacles.palm_failures``), a
    ``width`` failure when the part the plates can hold (``pose.held_extents``: at least
    ``obstacles.OBSTACLE_MIN_M`` above the support) is thinner than ``gripper.min_opening_m``; and
    whether a rule refused one."""
    todo = [i for i, (c, d_at) in enumerate(judged) if c.proper and d_at is not None]
    thin_rule = gripper.min_opening_m > 0 and plane is not None
    if not todo or (palm is None and not thin_rule):
        return judged, False
    rects = [judged[i][0].rect for i in todo]
    poses = _pose.grasp_poses(rects, [judged[i][1] for i in todo], view, intrinsics, gripper, plane)
    rots = [p[3] for p in poses]
    extra: list[list[RuleFailure]] = [[] for _ in todo]
    if palm is not None:
        for e, f in zip(extra, _obs.palm_failures(np.array([p[0] for p in poses]), np.array(rots), palm, gripper)):
            if f is not None:
                e.append(f)
    if thin_rule:
        held = _pose.held_extents(rects, poses, view, intrinsics, plane, gripper.plate_length_m, _obs.OBSTACLE_MIN_M)
        for e, x in zip(extra, held.tolist()):
            if x < gripper.min_opening_m:  # NaN compares False: too few points, no verdict
                e.append(
                    RuleFailure(
                        "width",
                        x,
                        gripper.min_opening_m,
                        f"the part the plates can hold is {x * 1000:.1f} mm across; they close to"
                        f" {gripper.min_opening_m * 1000:.1f} mm",
                    )
                )
    out = list(judged)
    for i, e in zip(todo, extra):
        if e:
            c, d_at = judged[i]
            out[i] = (dataclasses.replace(c, failures=c.failures + tuple(e)), d_at)
    return out, any(extra)


def _order(masks, hgt, sup, depth, intrinsics, gripper) -> _ranking.ObjectOrder | None:
    """Which objects are exposed and which low (``ranking.object_order``); None for one object or no heights."""
    if len(masks) < 2 or (hgt is None and sup is None):
        return None

    def heights(i, m):
        return hgt[m] if hgt is not None else sup.heights(depth, np.flatnonzero(m))

    return _ranking.object_order(masks, heights, depth, intrinsics, gripper)


def _touches_border(m: np.ndarray) -> bool:
    return bool(m[0].any() or m[-1].any() or m[:, 0].any() or m[:, -1].any())


def plan(
    frame: RGBDFrame,
    intrinsics: CameraIntrinsics,
    gripper: GripperSpec = GripperSpec(),
    params: PlannerParams = PlannerParams(),
    background: RGBDFrame | None = None,
    mask: np.ndarray | None = None,
) -> PlanResult:
    """Plan grasps for every object of one RGB-D frame.

    Parameters
    ----------
    frame : RGBDFrame
        The registered colour and depth images.
    intrinsics : CameraIntrinsics
        The camera's pinhole intrinsics, for the frame's size.
    gripper : GripperSpec, default GripperSpec()
        The parallel gripper the rules and the 7-D grasps are for.
    params : PlannerParams, default PlannerParams()
        The method's parameters (the paper's defaults).
    background : RGBDFrame or None, default None
        The empty table, for background subtraction (Eq. 2-3).
    mask : ndarray of bool or None, default None
        The objects' pixels, instead of segmentation; wins over ``background``.

    Returns
    -------
    PlanResult
        Every candidate of every K tried, the ranked grasps and why none is viable.

    Raises
    ------
    PlannerInputError
        An input is unusable; ``field`` names it.
    """
    t_start = time.perf_counter()
    _validate(frame, intrinsics, gripper, params, background)
    seg = _seg.segment(frame, intrinsics, params, background=background, mask=mask)
    t_seg = time.perf_counter()
    tm = {"fit": 0.0, "rectangles": 0.0, "quality": 0.0, "pose": 0.0}
    masks = tuple(seg.object_masks)
    boxes = getattr(seg, "object_boxes", None)  # background mode: each mask's bounding box (speed only)
    if len(masks) == 1 or not masks:
        collide_mask = masks[0] if masks else None
    elif boxes is not None:  # = labels > 0, without building the full-frame labels
        collide_mask = np.zeros(masks[0].shape, bool)
        for mb, (y0, y1, x0, x1) in zip(masks, boxes):
            collide_mask[y0:y1, x0:x1] |= mb[y0:y1, x0:x1]
    else:
        collide_mask = seg.labels > 0
    plane = getattr(seg, "support_plane", None)
    up = None
    if plane is not None:
        up = np.asarray(plane[:3], float)
        up = up / np.linalg.norm(up)
    depth = frame.depth_m
    hgt = getattr(seg, "height_m", None)  # heights above the support (plane mode): grip only the reachable top
    sup = getattr(seg, "support", None)  # background mode: heights on demand (docs/decisions.md)
    sup_h = None
    candidates: list[Candidate] = []
    k_chosen: dict[int, int] = {}
    em_iters: dict[int, dict[int, int]] = {}
    traces: list[ObjectTrace] = []
    ref_depths: dict[int, float] = {}
    notes: list[str] = []
    views: list[ObjectView] = []
    for obj_id, m in enumerate(masks, start=1):
        t0 = time.perf_counter()
        rng = np.random.default_rng([params.seed, obj_id])
        rng_q = np.random.default_rng([params.seed, obj_id, 1])  # S(R) draws: their own stream (module doc)
        top = (
            _seg.reachable_top(m, hgt, gripper.finger_depth_m, params.min_object_px, collide_mask)
            if hgt is not None
            else None
        )
        box = boxes[obj_id - 1] if boxes is not None else None
        view = ObjectView(m, depth, collide_mask, box=box) if top is None else ObjectView(top[0], depth, top[1])
        if hgt is None and sup is not None:
            hs = sup.heights(depth, view.flat[::_HEIGHT_SCREEN_STEP])  # screening: every 8th pixel (docs/decisions.md)
            if hs.size and float(np.fmax.reduce(hs)) - float(np.fmin.reduce(hs)) > gripper.finger_depth_m:
                if collide_mask is m:  # one object: its own pixels suffice
                    top = _seg.reachable_top_pixels(
                        m.shape, view.flat, sup.heights(depth, view.flat), gripper.finger_depth_m, params.min_object_px
                    )
                    if top is not None:
                        view = ObjectView(top[0], depth, None, flat=top[1])
                else:  # neighbours' heights matter too: the whole frame, once per plan
                    if sup_h is None:
                        sup_h = sup.heights(depth)
                    top = _seg.reachable_top(m, sup_h, gripper.finger_depth_m, params.min_object_px, collide_mask)
                    if top is not None:
                        view = ObjectView(top[0], depth, top[1])
        view, palm = _with_surroundings(
            view, m, box, hgt, sup, depth, intrinsics, gripper, len(masks) < params.max_objects, plane
        )
        views.append(view)
        pts = _mx.sample_points_flat(view.flat, m.shape[1], params.n_points, rng)
        feats = _mx.prepare(pts)
        tm["fit"] += time.perf_counter() - t0
        border = (
            _touches_border(m)
            if box is None
            else (box[0] == 0 or box[2] == 0 or box[1] == m.shape[0] or box[3] == m.shape[1])
        )
        if border:
            notes.append(f"object {obj_id} touches the image border; its shape is incomplete")
        fits: list[FitTrace] = []
        em_iters[obj_id] = {}
        chosen = None
        posed_out = False  # a pose rule refused a rectangle the image rules passed
        for k in range(1, params.k_max + 1):
            if pts.shape[0] < 3 * k:
                notes.append(f"object {obj_id}: too few points ({pts.shape[0]}) for K={k}")
                break
            t0 = time.perf_counter()
            mix = _mx.fit_mixture(
                pts, k, rng, params.em_variant, params.fuzziness, params.em_tol, params.em_max_iters, features=feats
            )
            t1 = time.perf_counter()
            tm["fit"] += t1 - t0
            em_iters[obj_id][k] = mix.iterations
            fits.append(
                FitTrace(k, mix.weights, mix.means_px, mix.covariances_px2, mix.variant, mix.iterations, mix.converged)
            )
            rects = [_rect.rectangle_from_gaussian(mix.means_px[i], mix.covariances_px2[i], params) for i in range(k)]
            judged = _judge(rects, list(range(k)), k, obj_id, view, intrinsics, gripper, params, rng_q, up, tm)
            judged, refused = _pose_rules(judged, view, intrinsics, gripper, plane, palm)
            posed_out |= refused
            any_proper = _keep(judged, candidates, ref_depths)
            if any_proper:
                chosen = k
                k_chosen[obj_id] = k
                break
        crowded = posed_out or (view.others_flat is not None and bool(view.others_flat.any()))
        if chosen is None and crowded and params.turned_rectangles and params.width_rule == "contacts":  # module doc
            rng_t = np.random.default_rng([params.seed, obj_id, 2])
            for fit in fits:
                rects, comps = [], []
                for i in range(fit.k):
                    for turn in _rect.TURNS_RAD:
                        rects.append(_rect.turned_rectangle(fit.means_px[i], fit.covariances_px2[i], turn, params))
                        comps.append(i)
                judged = _judge(rects, comps, fit.k, obj_id, view, intrinsics, gripper, params, rng_t, up, tm)
                judged, _ = _pose_rules(judged, view, intrinsics, gripper, plane, palm)
                if any(c.proper for c, _ in judged):
                    _keep(judged, candidates, ref_depths)
                    chosen = fit.k
                    k_chosen[obj_id] = fit.k
                    break
        traces.append(ObjectTrace(obj_id, pts, tuple(fits), chosen, border))
        if chosen is None:
            notes.append(f"object {obj_id}: no proper rectangle for K = 1..{max(em_iters[obj_id], default=0)}")
            _score_fallback(candidates, obj_id, ref_depths, view, intrinsics, gripper, rng_q, params, up)
    order = _order(masks, hgt, sup, depth, intrinsics, gripper)
    t0 = time.perf_counter()
    grasps = []
    placed: dict[int, list[tuple[Candidate, float]]] = {}  # per object, in candidate order
    for c in candidates:
        d_at = ref_depths.get(id(c))
        if d_at is None:
            continue  # no depth: it cannot be placed in 3-D (its failure says so)
        if c.object_id in k_chosen and c.k != k_chosen[c.object_id]:
            continue  # a proper K was found: only its candidates become grasps
        placed.setdefault(c.object_id, []).append((c, d_at))
    for obj_id, items in placed.items():  # an object's poses in one batch
        poses = _pose.grasp_poses(
            [c.rect for c, _ in items], [d for _, d in items], views[obj_id - 1], intrinsics, gripper, plane
        )
        for (c, _), (pos, quat, width_m, _) in zip(items, poses):
            grasps.append(Grasp(pos, quat, width_m, c.quality, c.object_id, c.proper, c))
    # No proper K: every candidate with depth has an S(R) (_score_fallback) and the non-viable are ranked
    # by it, not by how much they miss (docs/decisions.md, "Planner pipeline").
    _ranking.rank(grasps, order)
    tm["pose"] += time.perf_counter() - t0
    t_end = time.perf_counter()
    timings = {"segment": (t_seg - t_start) * 1e3}
    timings.update({k: v * 1e3 for k, v in tm.items()})
    timings["total"] = (t_end - t_start) * 1e3
    if not masks:
        message = seg.message or "no object found in the frame"
    elif not any(g.viable for g in grasps):
        message = "no viable grasp: " + "; ".join(notes)
    else:
        message = "; ".join(notes)
    return PlanResult(
        tuple(grasps),
        tuple(candidates),
        k_chosen,
        em_iters,
        timings,
        len(masks),
        message,
        masks,
        tuple(traces),
        seg.method,
    )
