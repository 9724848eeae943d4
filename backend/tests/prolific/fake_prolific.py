"""A fake Prolific: the API endpoints a study uses, as documented, with faults on demand.

Used by the tests in-process (`FakeProlific().start()` serves it on 127.0.0.1 in a thread) and
by the e2e suite as a process (`python fake_prolific.py --port N --deliver`). State is in
memory. Test-only controls live under /fake/: a participant joins, returns, completes; faults
(429, 500, a slow answer) for the next requests; duplicated webhooks.

Documented behaviour kept here (each rule's comment names the reference page it follows):
a study is created UNPUBLISHED and goes ACTIVE on PUBLISH; after publishing its places can
only be increased, and increasing them reopens an AWAITING REVIEW or COMPLETED study; STOP
leaves it AWAITING REVIEW or COMPLETED; RETURNED, TIMED-OUT and REJECTED submissions give
their place back; a reward under the minimum hourly rate is refused; a bulk bonus is set up
(decimal amount, fees and VAT, in pence/cents) and every pay request for it pays again; bulk
approve takes one of two bodies, answers a string and approves later; a rejection needs a
category and a 100-character message; a return can be requested; a completion code with
FIXED_SCREEN_OUT_PAYMENT pays a fixed screen-out reward and leaves the submission SCREENED
OUT, holding its place (/fake/submissions/{id}/code enters a code); webhooks are signed with
base64(HMAC-SHA256(secret, timestamp + body)), carry an X-Event-ID that stays the same on
every redelivery, and may arrive more than once and in any order.
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import contextlib
import hashlib
import hmac
import itertools
import json
import math
import secrets
import socket
import threading
import time
from dataclasses import dataclass, field
from decimal import ROUND_HALF_UP, Decimal
from typing import Any

import httpx
import uvicorn
from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse, Response

TOKEN = "fake-prolific-token"
# Submissions holding a place (docs.prolific.com/api-reference/submissions/submission-object;
# researcher help "Why do I have more participants than requested?": RETURNED, TIMED-OUT and
# REJECTED ones do not count towards the places).
HOLDING = {"RESERVED", "ACTIVE", "AWAITING REVIEW", "APPROVED", "SCREENED OUT"}
PLACEHOLDERS = ("{{%PROLIFIC_PID%}}", "{{%STUDY_ID%}}", "{{%SESSION_ID%}}")
# Bonuses cost a service fee of a third of the amount, plus VAT on the fee where it applies
# (researcher-help.prolific.com, "How to Resolve an Underpaying Study with Bonus Payments":
# "~33.33% service charge on each bonus payment + VAT where applicable"); the set-up answer
# gives amount, fees, vat and total_amount as decimals (docs.prolific.com/api-reference/
# bonuses/create-bonus-payments). A UK account's 20 % VAT here, so the fees are never whole.
FEE_RATE = Decimal(1) / Decimal(3)
VAT_RATE = Decimal("0.2")
HUNDREDTH = Decimal("0.01")
# At most 200 participants per set-up request (Prolific's bonuses API).
BONUS_BATCH = 200
# The minimum reward per hour, computed on the estimated completion time: £6 / $8
# (researcher-help.prolific.com, "Prolific's payment principles"), in pence/cents.
MIN_HOURLY = {"GBP": 600, "USD": 800}
# Prolific, "New Custom Screening (July 2025)": a completion code whose action is
# FIXED_SCREEN_OUT_PAYMENT pays every screened-out participant fixed_screen_out_reward
# (pence/cents, at least £0.10 / $0.14) whatever their time, for at most `slots` of them
# (then the study is paused); only one code may carry it. The submission is SCREENED OUT,
# which keeps its place.
MIN_SCREEN_OUT = {"GBP": 10, "USD": 14}
# docs.prolific.com/api-reference/submissions/transition-submission: REJECT needs one of
# these categories and a message of at least 100 characters.
REJECTION_CATEGORIES = {
    "TOO_QUICKLY",
    "TOO_SLOWLY",
    "FAILED_INSTRUCTIONS",
    "INCOMP_LONGITUDINAL",
    "FAILED_CHECK",
    "LOW_EFFORT",
    "MALINGERING",
    "NO_CODE",
    "BAD_CODE",
    "NO_DATA",
    "UNSUPP_DEVICE",
    "OTHER",
}


def _error(status: int, detail: Any) -> JSONResponse:
    return JSONResponse({"error": {"status": status, "detail": detail}}, status_code=status)


@dataclass
class Hold:
    """A slow answer that the test lets go of: the fake holds the request from `begun` until
    `release` is set (or the fault's delay has passed), then sets `ended` and answers. A
    test can so tell "answered while Prolific was still holding the request" from "waited
    for Prolific" without a clock."""

    begun: threading.Event = field(default_factory=threading.Event)
    release: threading.Event = field(default_factory=threading.Event)
    ended: threading.Event = field(default_factory=threading.Event)


@dataclass
class Fault:
    status: int = 0  # 0: answer slowly instead (a timeout for the client)
    delay: float = 0.0  # with `hold`: the longest it holds the request
    path: str = "/api/"  # prefix of the paths it hits
    method: str = ""  # any method when empty
    after: bool = False  # do the work, then fail (the answer is lost on the way back)
    hold: Hold | None = None  # a slow answer ended by the test (at the latest after delay)


@dataclass
class State:
    studies: dict[str, dict[str, Any]] = field(default_factory=dict)
    submissions: dict[str, dict[str, Any]] = field(default_factory=dict)
    bulks: dict[str, dict[str, Any]] = field(default_factory=dict)
    subscriptions: dict[str, dict[str, Any]] = field(default_factory=dict)
    secret: str | None = None
    faults: list[Fault] = field(default_factory=list)
    requests: list[tuple[str, str]] = field(default_factory=list)
    outbox: list[tuple[str, dict[str, str], bytes]] = field(default_factory=list)
    # every delivery queued, kept for /fake/webhooks/replay (Prolific redelivers for 24 h)
    sent: list[tuple[str, dict[str, str], bytes]] = field(default_factory=list)
    projects: dict[str, dict[str, Any]] = field(default_factory=dict)
    places_asked: list[tuple[str, int]] = field(default_factory=list)  # every places PATCH
    paid_bonuses: list[tuple[str, int]] = field(default_factory=list)  # (PID, cents) actually paid
    screen_out_paid: list[tuple[str, int]] = field(default_factory=list)  # (PID, cents)
    approving: list[str] = field(default_factory=list)  # bulk approvals not yet carried out
    drop_approvals: int = 0  # the next N asked-for approvals never go through
    currency: str = "GBP"  # the account's currency (the minimum hourly reward depends on it)


class FakeProlific:
    def __init__(self, *, deliver: bool = False, page_size: int = 3) -> None:
        self.state = State()
        self.deliver = deliver  # post webhooks at once (process mode) or queue them (outbox)
        self.page_size = page_size
        self.lock = threading.RLock()
        self.ids = itertools.count(1)
        self.app = self._build()
        self.server: uvicorn.Server | None = None
        self.url = ""

    # -- helpers ------------------------------------------------------------------------------
    def _id(self, prefix: str) -> str:
        return f"{prefix}{next(self.ids):06d}{secrets.token_hex(4)}"

    def taken(self, study_id: str) -> int:
        return sum(
            1
            for s in self.state.submissions.values()
            if s["study_id"] == study_id and s["status"] in HOLDING
        )

    def _under_minimum(self, study: dict[str, Any]) -> str:
        """Prolific refuses a reward whose hourly rate on the estimated time is under its
        minimum (researcher-help.prolific.com, "Prolific's payment principles": £6 / $8 an
        hour; participant help "Underpaying studies": "they can't set their reward lower")."""
        minimum = MIN_HOURLY.get(self.state.currency, 600)
        reward, minutes = study.get("reward"), study.get("estimated_completion_time")
        if not isinstance(reward, int) or not isinstance(minutes, int) or minutes < 1:
            return ""
        if reward * 60 < minimum * minutes:
            return (
                f"the reward per hour ({reward * 60 / minutes / 100:.2f}) is under the minimum "
                f"of {minimum / 100:.2f} {self.state.currency}"
            )
        return ""

    def _screen_out_problem(self, codes: list[dict[str, Any]]) -> str:
        """What is wrong with the codes' FIXED_SCREEN_OUT_PAYMENT actions (see MIN_SCREEN_OUT)."""
        found = [
            a
            for c in codes
            for a in c.get("actions") or []
            if a.get("action") == "FIXED_SCREEN_OUT_PAYMENT"
        ]
        if len(found) > 1:
            return "FIXED_SCREEN_OUT_PAYMENT may be on one completion code only"
        for action in found:
            least = MIN_SCREEN_OUT.get(self.state.currency, 10)
            cents, slots = action.get("fixed_screen_out_reward"), action.get("slots")
            if not isinstance(cents, int) or cents < least:
                return f"fixed_screen_out_reward must be at least {least} (pence/cents)"
            if not isinstance(slots, int) or slots < 1:
                return "slots must be a positive whole number"
        return ""

    def submit_code(self, submission_id: str, code: str) -> dict[str, Any]:
        """The participant enters `code` on Prolific: its actions are carried out (the study
        object's completion_codes: MANUALLY_REVIEW leaves the submission AWAITING REVIEW,
        AUTOMATICALLY_APPROVE approves it, REQUEST_RETURN asks for a return,
        FIXED_SCREEN_OUT_PAYMENT screens it out and pays the fixed reward)."""
        with self.lock:
            sub = self.state.submissions[submission_id]
            study = self.state.studies[sub["study_id"]]
            found = [c for c in study["completion_codes"] if c["code"] == code]
            if not found or sub["status"] != "ACTIVE":
                raise ValueError(f"code {code!r} cannot be entered for a {sub['status']} one")
            actions = {a["action"]: a for a in found[0]["actions"]}
            if "FIXED_SCREEN_OUT_PAYMENT" in actions:
                action = actions["FIXED_SCREEN_OUT_PAYMENT"]
                screened = [
                    s
                    for s in self.state.submissions.values()
                    if s["study_id"] == study["id"] and s["status"] == "SCREENED OUT"
                ]
                if len(screened) >= action["slots"]:
                    raise ValueError("no screen-out slots left")
                pay = (sub["participant_id"], action["fixed_screen_out_reward"])
                self.state.screen_out_paid.append(pay)
                self.set_status(submission_id, "SCREENED OUT")
                if len(screened) + 1 >= action["slots"] and study["status"] == "ACTIVE":
                    study["status"] = "PAUSED"
                return dict(sub)
            if "REQUEST_RETURN" in actions:
                sub["return_requested"] = "2026-12-15T00:00:00Z"
            approve = "AUTOMATICALLY_APPROVE" in actions
            return self.set_status(submission_id, "APPROVED" if approve else "AWAITING REVIEW")

    def carry_out_approvals(self) -> None:
        """Bulk approvals happen after the answer (docs.prolific.com/api-reference/
        submissions/bulk-approve-submissions answers "Bulk approve in progress"): they are
        carried out here, at the next read of the submissions; `drop_approvals` of them
        never go through, as a retry must then notice."""
        with self.lock:
            todo, self.state.approving = self.state.approving, []
            for sid in todo:
                if self.state.drop_approvals > 0:
                    self.state.drop_approvals -= 1
                    continue
                if self.state.submissions[sid]["status"] == "AWAITING REVIEW":
                    self.set_status(sid, "APPROVED")

    def _study_view(self, study: dict[str, Any]) -> dict[str, Any]:
        return {**study, "places_taken": self.taken(study["id"])}

    def restate(self, study: dict[str, Any]) -> None:
        """A study that is full or stopped is AWAITING REVIEW while a submission awaits
        review, then COMPLETED (docs.prolific.com/api-reference/studies/the-study-object:
        "AWAITING REVIEW: all participants' submissions are completed and not all have been
        reviewed yet; COMPLETED: you have approved all participant submissions required")."""
        subs = [s for s in self.state.submissions.values() if s["study_id"] == study["id"]]
        full = self.taken(study["id"]) >= study["total_available_places"] and not any(
            s["status"] in ("RESERVED", "ACTIVE") for s in subs
        )
        if study["status"] == "ACTIVE" and not full:
            return
        if study["status"] in ("ACTIVE", "AWAITING REVIEW", "COMPLETED"):
            waiting = any(s["status"] == "AWAITING REVIEW" for s in subs)
            study["status"] = "AWAITING REVIEW" if waiting else "COMPLETED"

    def _notify(self, submission: dict[str, Any], duplicate: bool = False) -> None:
        body = json.dumps(
            {
                "resource_id": submission["id"],
                "event_type": "submission.status.change",
                "participant_id": submission["participant_id"],
                "status": submission["status"],
            }
        ).encode()
        if not self.state.secret:
            return
        for sub in self.state.subscriptions.values():
            if not sub["is_enabled"] or sub["event_type"] != "submission.status.change":
                continue
            # Webhooks guide, "Idempotency and the X-Event-ID Header": one id per event, the
            # same on every redelivery; "Handling event order with X-Timestamp": when sent.
            headers = {
                "Content-Type": "application/json",
                "X-Event-ID": self._id("evt"),
                "X-Timestamp": str(int(time.time())),
                **self.signed(body),
            }
            for _ in range(2 if duplicate else 1):  # delivered at least once
                self.state.outbox.append((sub["target_url"], headers, body))
            self.state.sent.append((sub["target_url"], headers, body))
        if self.deliver:  # on a thread: the target may call this fake back while it answers
            send = lambda url, headers, body: httpx.post(url, content=body, headers=headers)  # noqa: E731
            threading.Thread(target=self.flush, args=(send,), daemon=True).start()

    def signed(self, body: bytes, when: float | None = None) -> dict[str, str]:
        """The signature headers of a delivery sent at `when` (now by default). Webhooks guide,
        "Verifying": X-Prolific-Request-Signature is base64(HMAC-SHA256(secret, timestamp +
        body)); X-Prolific-Request-Timestamp is the UNIX time the request was sent."""
        assert self.state.secret
        ts = str(int(time.time() if when is None else when))
        sig = hmac.new(self.state.secret.encode(), ts.encode() + body, hashlib.sha256).digest()
        return {
            "X-Prolific-Request-Signature": base64.b64encode(sig).decode(),
            "X-Prolific-Request-Timestamp": ts,
        }

    def flush(self, send: Any) -> int:
        """Deliver the queued webhooks with `send(url, headers, body)`."""
        with self.lock:
            items, self.state.outbox = self.state.outbox, []
        for url, headers, body in items:
            # the target is down: Prolific would retry later; the fake drops it
            with contextlib.suppress(Exception):
                send(url, headers, body)
        return len(items)

    def set_status(self, submission_id: str, status: str, duplicate: bool = False) -> dict:
        with self.lock:
            sub = self.state.submissions[submission_id]
            sub["status"] = status
            self.restate(self.state.studies[sub["study_id"]])
            self._notify(sub, duplicate)
            return dict(sub)

    def join(self, study_id: str, participant_id: str) -> dict[str, Any]:
        """A participant takes a place (Prolific's RESERVED → ACTIVE) and gets the study link."""
        with self.lock:
            study = self.state.studies[study_id]
            if study["status"] != "ACTIVE":
                raise ValueError(f"study is {study['status']}")
            if self.taken(study_id) >= study["total_available_places"]:
                raise ValueError("no places left")
            sid = self._id("sub")
            self.state.submissions[sid] = {
                "id": sid,
                "study_id": study_id,
                "participant_id": participant_id,
                "status": "ACTIVE",
                "started_at": "2026-12-15T00:00:00Z",
            }
            url = study["external_study_url"]
            for ph, value in zip(PLACEHOLDERS, (participant_id, study_id, sid), strict=True):
                url = url.replace(ph, value)
            return {"submission_id": sid, "url": url}

    # -- the app ------------------------------------------------------------------------------
    def _build(self) -> FastAPI:
        app = FastAPI(title="fake Prolific")
        st = self.state

        @app.middleware("http")
        async def gate(request: Request, call_next: Any) -> Response:
            path = request.url.path
            if path.startswith("/api/"):
                st.requests.append((request.method, path))
                if request.headers.get("authorization") != f"Token {TOKEN}":
                    return _error(401, "Invalid token.")
                fault = None
                with self.lock:
                    for f in st.faults:
                        if path.startswith(f.path) and f.method in ("", request.method):
                            fault = f
                            st.faults.remove(f)
                            break
                if fault is not None and fault.after:
                    await call_next(request)
                    return JSONResponse({"error": {"detail": "injected fault"}}, status_code=502)
                if fault is not None:
                    if fault.status:
                        headers = {"Retry-After": "0"} if fault.status == 429 else {}
                        return JSONResponse(
                            {"error": {"detail": "injected fault"}},
                            status_code=fault.status,
                            headers=headers,
                        )
                    if fault.hold is not None:
                        fault.hold.begun.set()
                        await asyncio.to_thread(fault.hold.release.wait, fault.delay)
                        fault.hold.ended.set()
                    else:
                        await asyncio.sleep(fault.delay)  # the client times out first
            return await call_next(request)

        # studies ---------------------------------------------------------------------------
        @app.post("/api/v1/studies/")
        async def create_study(request: Request) -> Response:
            body = await request.json()
            problems: dict[str, str] = {}
            for key in ("name", "description", "external_study_url", "completion_codes"):
                if not body.get(key):
                    problems[key] = "This field is required."
            for key in ("total_available_places", "reward", "estimated_completion_time"):
                if not isinstance(body.get(key), int) or body[key] < 1:
                    problems[key] = "A positive whole number is required."
            url = body.get("external_study_url") or ""
            if any(ph not in url for ph in PLACEHOLDERS):
                problems["external_study_url"] = "must carry PROLIFIC_PID, STUDY_ID, SESSION_ID"
            # Researcher help "Setting the Maximum Allowed Time": at least 2 + X + 2·√X
            # minutes for an estimated time of X minutes.
            estimated = body.get("estimated_completion_time")
            most = body.get("maximum_allowed_time")
            if isinstance(estimated, int) and most is not None:
                floor = 2 + estimated + 2 * math.sqrt(estimated)
                if not isinstance(most, int) or most < floor:
                    problems["maximum_allowed_time"] = f"must be at least {math.ceil(floor)}"
            # Studies → Create a draft study: `project` is a project id of the workspace.
            if "project" in body and body["project"] not in st.projects:
                problems["project"] = "unknown project"
            if body.get("prolific_id_option") != "url_parameters":
                problems["prolific_id_option"] = "expected url_parameters"
            codes = body.get("completion_codes") or []
            if len({c.get("code") for c in codes}) != len(codes) or any(
                not c.get("code_type") or not c.get("actions") for c in codes
            ):
                problems["completion_codes"] = "each code needs a code_type and actions, unique"
            if why := self._screen_out_problem(codes):
                problems["completion_codes"] = why
            if not problems and (why := self._under_minimum(body)):
                problems["reward"] = why
            if problems:
                return _error(400, problems)
            with self.lock:
                sid = self._id("study")
                st.studies[sid] = {**body, "id": sid, "status": "UNPUBLISHED"}
                return JSONResponse(self._study_view(st.studies[sid]), status_code=201)

        def _study(study_id: str) -> dict[str, Any] | None:
            return st.studies.get(study_id)

        @app.get("/api/v1/studies/{study_id}/")
        def get_study(study_id: str) -> Response:
            study = _study(study_id)
            if study is None:
                return _error(404, "Not found.")
            return JSONResponse(self._study_view(study))

        @app.patch("/api/v1/studies/{study_id}/")
        async def patch_study(study_id: str, request: Request) -> Response:
            study = _study(study_id)
            if study is None:
                return _error(404, "Not found.")
            body = await request.json()
            places = body.get("total_available_places")
            with self.lock:
                if places is not None:
                    st.places_asked.append((study_id, places))
                    if not isinstance(places, int) or places < self.taken(study_id):
                        return _error(
                            400,
                            {"total_available_places": "cannot be below the places taken"},
                        )
                    # Researcher help "Increasing places" and Studies → Update a study: once
                    # published, places can only be increased ...
                    if (
                        study["status"] != "UNPUBLISHED"
                        and places < study["total_available_places"]
                    ):
                        return _error(
                            400,
                            {
                                "total_available_places": "can only be increased once the "
                                "study is published"
                            },
                        )
                    grew = places > study["total_available_places"]
                    study["total_available_places"] = places
                    # ... and increasing them reopens an AWAITING REVIEW or COMPLETED study.
                    if grew and study["status"] in ("AWAITING REVIEW", "COMPLETED"):
                        study["status"] = "ACTIVE"
                        study.pop("stopped", None)
                return JSONResponse(self._study_view(study))

        @app.post("/api/v1/studies/{study_id}/transition/")
        async def transition_study(study_id: str, request: Request) -> Response:
            study = _study(study_id)
            if study is None:
                return _error(404, "Not found.")
            action = (await request.json()).get("action")
            moves = {
                "PUBLISH": ({"UNPUBLISHED"}, "ACTIVE"),
                "PAUSE": ({"ACTIVE"}, "PAUSED"),
                "START": ({"PAUSED"}, "ACTIVE"),
                "STOP": ({"ACTIVE", "PAUSED"}, "AWAITING REVIEW"),
            }
            if action not in moves or study["status"] not in moves[action][0]:
                return _error(400, f"cannot {action} a study that is {study['status']}")
            with self.lock:
                study["status"] = moves[action][1]
                # The study object: a stopped study is AWAITING REVIEW, or COMPLETED when no
                # submission awaits review (active participants may still finish).
                if action == "STOP":
                    self.restate(study)
            return JSONResponse(self._study_view(study))

        @app.get("/api/v1/studies/{study_id}/submissions/")
        def list_submissions(study_id: str, offset: int = 0) -> Response:
            self.carry_out_approvals()
            rows = [s for s in st.submissions.values() if s["study_id"] == study_id]
            page = rows[offset : offset + self.page_size]
            nxt = offset + self.page_size
            links = {
                "next": {
                    "href": f"/api/v1/studies/{study_id}/submissions/?offset={nxt}"
                    if nxt < len(rows)
                    else None
                }
            }
            return JSONResponse({"results": page, "_links": links, "meta": {"count": len(rows)}})

        # submissions -----------------------------------------------------------------------
        @app.get("/api/v1/submissions/")
        def list_all_submissions(study: str = "", participant_id: str = "") -> Response:
            """Submissions → List submissions: filtered by study (and here by participant)."""
            rows = [
                s
                for s in st.submissions.values()
                if (not study or s["study_id"] == study)
                and (not participant_id or s["participant_id"] == participant_id)
            ]
            return JSONResponse({"results": rows, "meta": {"count": len(rows)}})

        @app.get("/api/v1/submissions/{submission_id}/")
        def get_submission(submission_id: str) -> Response:
            """Submissions → Retrieve a submission (404 for an id Prolific never issued)."""
            sub = st.submissions.get(submission_id)
            if sub is None:
                return _error(404, "Not found.")
            return JSONResponse(sub)

        @app.post("/api/v1/submissions/{submission_id}/transition/")
        async def transition_submission(submission_id: str, request: Request) -> Response:
            """docs.prolific.com/api-reference/submissions/transition-submission: APPROVE or
            REJECT a submission awaiting review; REJECT needs a rejection_category and a
            message of at least 100 characters; the same request twice is ignored (the
            endpoint is idempotent); a changed status is never restored."""
            sub = st.submissions.get(submission_id)
            if sub is None:
                return _error(404, "Not found.")
            body = await request.json()
            action = body.get("action")
            target = {"APPROVE": "APPROVED", "REJECT": "REJECTED"}.get(action)
            if target is None:
                return _error(400, {"action": f"unknown action {action!r}"})
            if sub["status"] == target:
                return JSONResponse(sub)  # idempotent
            if action == "REJECT":
                problems = {}
                if len(body.get("message") or "") < 100:
                    problems["message"] = "Ensure this field has at least 100 characters."
                if body.get("rejection_category") not in REJECTION_CATEGORIES:
                    problems["rejection_category"] = "A valid category is required."
                if problems:
                    return _error(400, problems)
            if sub["status"] != "AWAITING REVIEW":
                return _error(400, f"cannot {action} a submission that is {sub['status']}")
            self.set_status(submission_id, target)
            return JSONResponse(st.submissions[submission_id])

        @app.post("/api/v1/submissions/{submission_id}/request-return/")
        async def request_return(submission_id: str, request: Request) -> Response:
            """docs.prolific.com/api-reference/submissions/request-submission-return: a
            message asks the participant to return; request_return_reasons is required.
            The status does not change until the participant returns."""
            sub = st.submissions.get(submission_id)
            if sub is None:
                return _error(404, "Not found.")
            reasons = (await request.json()).get("request_return_reasons")
            if not isinstance(reasons, list) or not reasons:
                return _error(400, {"request_return_reasons": "This field is required."})
            if sub["status"] not in ("ACTIVE", "AWAITING REVIEW"):
                return _error(400, f"cannot ask to return a submission that is {sub['status']}")
            sub["return_requested"] = "2026-12-15T00:00:00Z"
            sub["return_reasons"] = reasons
            view = {"id": sub["id"], "status": sub["status"], "participant": sub["participant_id"]}
            return JSONResponse({**view, "return_requested": sub["return_requested"]})

        @app.post("/api/v1/submissions/bulk-approve/")
        async def bulk_approve(request: Request) -> Response:
            """docs.prolific.com/api-reference/submissions/bulk-approve-submissions: one of
            two bodies, study_id + participant_ids, or submission_ids (which need not be of
            one study); the answer is the string "Bulk approve in progress" and the
            approvals are carried out afterwards (carry_out_approvals)."""
            body = await request.json()
            keys = set(body) if isinstance(body, dict) else set()
            with self.lock:
                if keys == {"submission_ids"}:
                    ids = list(body["submission_ids"] or [])
                elif keys == {"study_id", "participant_ids"}:
                    by_pid = {
                        s["participant_id"]: s["id"]
                        for s in st.submissions.values()
                        if s["study_id"] == body["study_id"]
                    }
                    ids = [by_pid.get(pid, f"?{pid}") for pid in body["participant_ids"] or []]
                else:
                    return _error(
                        400,
                        "expected either study_id and participant_ids, or submission_ids, "
                        f"not {sorted(keys)}",
                    )
                if not ids:
                    return _error(400, "no submissions to approve")
                for sid in ids:
                    sub = st.submissions.get(sid)
                    if sub is None:
                        return _error(400, f"submission {sid} does not exist")
                    if sub["status"] != "AWAITING REVIEW":
                        return _error(400, f"submission {sid} is {sub['status']}")
                st.approving += ids
            return JSONResponse("Bulk approve in progress", status_code=200)

        # bonuses ---------------------------------------------------------------------------
        @app.post("/api/v1/submissions/bonus-payments/")
        async def create_bonuses(request: Request) -> Response:
            body = await request.json()
            study_id = body.get("study_id")
            if study_id not in st.studies:
                return _error(400, {"study_id": "unknown study"})
            pids = {
                s["participant_id"] for s in st.submissions.values() if s["study_id"] == study_id
            }
            lines = []
            for raw in (body.get("csv_bonuses") or "").strip().splitlines():
                try:
                    pid, amount = (x.strip() for x in raw.split(","))
                    cents = int((Decimal(amount) * 100).to_integral_value())
                except (ValueError, ArithmeticError):
                    return _error(400, {"csv_bonuses": f"cannot read line {raw!r}"})
                if pid not in pids:
                    return _error(400, {"csv_bonuses": f"{pid} took no part in this study"})
                lines.append((pid, cents))
            if not lines:
                return _error(400, {"csv_bonuses": "no bonuses"})
            if len(lines) > BONUS_BATCH:
                return _error(400, {"csv_bonuses": f"at most {BONUS_BATCH} bonuses at a time"})
            amount = Decimal(sum(c for _, c in lines))
            fees = (amount * FEE_RATE).quantize(HUNDREDTH, rounding=ROUND_HALF_UP)
            vat = (fees * VAT_RATE).quantize(HUNDREDTH, rounding=ROUND_HALF_UP)
            bid = self._id("bulk")
            st.bulks[bid] = {
                "id": bid,
                "study": study_id,
                "lines": lines,
                "amount": amount,
                "fees": fees,
                "vat": vat,
                "total_amount": amount + fees + vat,
                "paid": 0,
            }
            view = {
                k: float(v) if isinstance(v, Decimal) else v
                for k, v in st.bulks[bid].items()
                if k not in ("lines", "paid")
            }
            return JSONResponse(view, status_code=201)

        @app.post("/api/v1/bulk-bonus-payments/{bulk_id}/pay/")
        def pay_bonuses(bulk_id: str) -> Response:
            """docs.prolific.com/api-reference/bonuses/pay-bonus-payments: "not idempotent.
            Sending multiple requests with the same bulk bonus payment ID will result in
            participants being paid multiple times": every request pays the bulk again."""
            with self.lock:
                bulk = st.bulks.get(bulk_id)
                if bulk is None:
                    return _error(404, "Not found.")
                bulk["paid"] += 1
                st.paid_bonuses += bulk["lines"]
            return JSONResponse({}, status_code=202)

        # hooks -----------------------------------------------------------------------------
        @app.get("/api/v1/workspaces/")
        def workspaces() -> Response:
            return JSONResponse({"results": [{"id": "ws-fake", "title": "My workspace"}]})

        # Projects → List / Create (a project belongs to one workspace).
        @app.get("/api/v1/workspaces/{workspace_id}/projects/")
        def list_projects(workspace_id: str) -> Response:
            rows = [p for p in st.projects.values() if p["workspace"] == workspace_id]
            return JSONResponse({"results": rows})

        @app.post("/api/v1/workspaces/{workspace_id}/projects/")
        async def create_project(workspace_id: str, request: Request) -> Response:
            title = (await request.json()).get("title")
            if not title:
                return _error(400, {"title": "This field is required."})
            pid = self._id("proj")
            st.projects[pid] = {"id": pid, "title": title, "workspace": workspace_id}
            return JSONResponse(st.projects[pid], status_code=201)

        @app.get("/api/v1/hooks/secrets/")
        def get_secrets(workspace_id: str = "") -> Response:
            found = [] if not st.secret else [{"id": "sec1", "value": st.secret}]
            return JSONResponse({"results": found})

        @app.post("/api/v1/hooks/secrets/")
        def create_secret() -> Response:
            st.secret = secrets.token_urlsafe(24)
            return JSONResponse({"id": "sec1", "value": st.secret, "workspace_id": "ws-fake"})

        @app.get("/api/v1/hooks/subscriptions/")
        def get_subscriptions(workspace_id: str = "") -> Response:
            return JSONResponse({"results": list(st.subscriptions.values())})

        @app.post("/api/v1/hooks/subscriptions/")
        async def subscribe(request: Request) -> Response:
            body = await request.json()
            if not body.get("target_url") or not body.get("event_type"):
                return _error(400, {"target_url": "required", "event_type": "required"})
            hid = self._id("hook")
            confirm = secrets.token_hex(8)
            st.subscriptions[hid] = {
                "id": hid,
                "event_type": body["event_type"],
                "target_url": body["target_url"],
                "is_enabled": False,
                "_confirm": confirm,
            }
            view = {k: v for k, v in st.subscriptions[hid].items() if k != "_confirm"}
            return JSONResponse(view, status_code=201, headers={"X-Hook-Secret": confirm})

        @app.post("/api/v1/hooks/subscriptions/{hook_id}/")
        async def confirm(hook_id: str, request: Request) -> Response:
            sub = st.subscriptions.get(hook_id)
            if sub is None:
                return _error(404, "Not found.")
            if (await request.json()).get("secret") != sub["_confirm"]:
                return _error(400, "wrong secret")
            sub["is_enabled"] = True
            return JSONResponse({k: v for k, v in sub.items() if k != "_confirm"})

        # test controls ---------------------------------------------------------------------
        @app.post("/fake/studies/{study_id}/join")
        async def fake_join(study_id: str, request: Request) -> Response:
            try:
                return JSONResponse(self.join(study_id, (await request.json())["participant_id"]))
            except (KeyError, ValueError) as err:
                return _error(400, str(err))

        @app.post("/fake/submissions/{submission_id}/status")
        async def fake_status(submission_id: str, request: Request) -> Response:
            body = await request.json()
            if submission_id not in st.submissions:
                return _error(404, "Not found.")
            return JSONResponse(
                self.set_status(submission_id, body["status"], bool(body.get("duplicate")))
            )

        @app.post("/fake/submissions/{submission_id}/code")
        async def fake_code(submission_id: str, request: Request) -> Response:
            if submission_id not in st.submissions:
                return _error(404, "Not found.")
            try:
                return JSONResponse(self.submit_code(submission_id, (await request.json())["code"]))
            except (KeyError, ValueError) as err:
                return _error(400, str(err))

        @app.post("/fake/faults")
        async def fake_faults(request: Request) -> Response:
            body = await request.json()
            for _ in range(int(body.get("count", 1))):
                st.faults.append(
                    Fault(
                        int(body.get("status", 0)),
                        float(body.get("delay", 0)),
                        body.get("path", "/api/"),
                        body.get("method", ""),
                        bool(body.get("after", False)),
                    )
                )
            return JSONResponse({"faults": len(st.faults)})

        @app.post("/fake/webhooks/replay")
        async def fake_replay(request: Request) -> Response:
            """Deliver again an event sent before for `submission_id` with `status`, late:
            the same X-Event-ID, X-Timestamp and body (webhooks guide, "Idempotency and the
            X-Event-ID Header": a redelivery keeps its id), signed `age` seconds ago (0: now,
            as a redelivery is). Answers with the status code and body the target gave."""
            body = await request.json()
            with self.lock:
                found = [
                    (url, headers, payload)
                    for url, headers, payload in st.sent
                    if json.loads(payload)["resource_id"] == body.get("submission_id")
                    and json.loads(payload)["status"] == body.get("status")
                ]
            if not found:
                return _error(404, "no such delivery was sent")
            url, headers, payload = found[-1]
            headers = {**headers, **self.signed(payload, time.time() - float(body.get("age", 0)))}
            async with httpx.AsyncClient(timeout=30) as http:
                answer = await http.post(url, content=payload, headers=headers)
            return JSONResponse(
                {
                    "status_code": answer.status_code,
                    "answer": answer.text,
                    "event_id": headers["X-Event-ID"],
                }
            )

        @app.get("/fake/state")
        def fake_state() -> Response:
            return JSONResponse(
                {
                    "studies": [self._study_view(s) for s in st.studies.values()],
                    "submissions": list(st.submissions.values()),
                    "bulks": [
                        {k: str(v) if isinstance(v, Decimal) else v for k, v in b.items()}
                        for b in st.bulks.values()
                    ],
                    "paid_bonuses": st.paid_bonuses,
                    "places_asked": st.places_asked,
                    "screen_out_paid": st.screen_out_paid,
                    "subscriptions": [
                        {k: v for k, v in s.items() if k != "_confirm"}
                        for s in st.subscriptions.values()
                    ],
                }
            )

        return app

    # -- serving ------------------------------------------------------------------------------
    def start(self, port: int = 0) -> FakeProlific:
        if port == 0:
            with socket.socket() as s:
                s.bind(("127.0.0.1", 0))
                port = s.getsockname()[1]
        config = uvicorn.Config(self.app, host="127.0.0.1", port=port, log_level="warning")
        self.server = uvicorn.Server(config)
        thread = threading.Thread(target=self.server.run, daemon=True)
        thread.start()
        deadline = time.monotonic() + 10
        while not self.server.started:
            if time.monotonic() > deadline:
                raise RuntimeError("the fake Prolific did not start")
            time.sleep(0.02)
        self.url = f"http://127.0.0.1:{port}"
        return self

    def stop(self) -> None:
        if self.server is not None:
            self.server.should_exit = True


def main() -> None:
    parser = argparse.ArgumentParser(description="Serve a fake Prolific API on 127.0.0.1.")
    parser.add_argument("--port", type=int, required=True)
    args = parser.parse_args()
    fake = FakeProlific(deliver=True)
    uvicorn.run(fake.app, host="127.0.0.1", port=args.port, log_level="warning")


if __name__ == "__main__":
    main()
