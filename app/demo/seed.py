"""The demo clinic: one user of each role, two patients, their visits and recordings.

The recordings are synthetic (``estimator.synthetic``) with known μ and k,
so that the demo's numbers can be checked against the truth. The demo is
seeded once, on the embedded database only; its passwords are public and
printed at every start, which is why production never seeds it.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.core.config import Settings
from app.core.db import session_factory
from app.identity.models import User
from app.identity.roles import Role
from app.identity.schemas import UserCreate
from app.identity.service import create_user, decide_proposal, find_user_by_email
from app.patients.models import Patient
from app.patients.schemas import PatientCreate
from app.patients.service import create_patient
from app.recordings.models import ChamberTest, Limb
from app.recordings.parameters import AnalysisParameters
from app.recordings.service import Upload
from app.recordings.storage import RawFileStore
from app.uploads.service import store_and_queue
from app.visits.schemas import VisitCreate
from app.visits.service import create_visit
from estimator.synthetic import DemoParameters, synthesize, write_recording


@dataclass(frozen=True)
class DemoUser:
    email: str
    name: str
    role: Role
    password: str


DEMO_USERS = (
    DemoUser("clinician@demo.chamberlab", "Demo Clinician", Role.CLINICIAN, "quiet-harbour-51"),
    DemoUser("therapist@demo.chamberlab", "Demo Therapist", Role.THERAPIST, "amber-orchard-27"),
    DemoUser("admin@demo.chamberlab", "Demo Admin", Role.ADMIN, "granite-violet-83"),
)


@dataclass(frozen=True)
class DemoPatient:
    study_code: str
    name: str
    affected: Limb
    diagnosis: str
    stage: str
    # Affected limb per visit: (μ kPa, k m²); the unaffected limb stays at HEALTHY.
    course: tuple[tuple[float, float], ...]


HEALTHY = (14.0, 4e-14)
DEMO_PATIENTS = (
    DemoPatient(
        "DEMO-001",
        "Alice Example",
        Limb.LEFT,
        "secondary lymphedema after cancer treatment",
        "II",
        ((7.5, 45e-14), (8.6, 30e-14), (9.4, 15e-14)),
    ),
    DemoPatient(
        "DEMO-002",
        "Bob Example",
        Limb.RIGHT,
        "primary lymphedema",
        "I",
        ((9.0, 25e-14), (9.8, 18e-14), (10.3, 12e-14)),
    ),
)
FIRST_VISIT = datetime(2026, 1, 12, 9, 30, tzinfo=UTC)
VISIT_INTERVAL = timedelta(days=28)
CIRCUMFERENCE_MM = {True: 600.0, False: 520.0}
R0_MM = 60.0
DEMO_SEEDED_MARKER = "demo-clinic-seeded"  # in the data directory


def synthetic_csv(params: DemoParameters) -> bytes:
    """The synthetic recording for ``params`` as the CSV file a plethysmograph would export."""
    with tempfile.TemporaryDirectory() as directory:
        path = Path(directory) / "recording.csv"
        write_recording(synthesize(params), path, params)
        return path.read_bytes()


def demo_recording_bytes(mu_kpa: float, k_m2: float, *, affected: bool, seed: int) -> bytes:
    """A synthetic recording of a limb with the given μ and k, as CSV bytes."""
    return synthetic_csv(
        DemoParameters(
            outer_radius_mm=CIRCUMFERENCE_MM[affected] / (2 * math.pi),
            core_radius_mm=R0_MM,
            shear_modulus_kpa=mu_kpa,
            permeability_m2=k_m2,
            seed=seed,
        )
    )


def _seed_patient(
    session: Session, store: RawFileStore, demo: DemoPatient, clinician: User, seed: int
) -> list[int]:
    patient = create_patient(
        session=session,
        data=PatientCreate(
            study_code=demo.study_code,
            name=demo.name,
            sex="unknown",
            diagnosis=demo.diagnosis,
            stage=demo.stage,
            affected_side=demo.affected.value,
        ),
        actor=clinician,
    )
    run_ids = []
    for number, affected_values in enumerate(demo.course):
        visit = create_visit(
            session=session,
            patient_id=patient.id,
            data=VisitCreate(
                visit_at=FIRST_VISIT + number * VISIT_INTERVAL,
                ipc_mode="sequential",
                ipc_chambers=4,
                ipc_pressures_mmhg=[50, 45, 40, 35],
                ipc_inflation_s=20,
                ipc_hold_s=30,
                ipc_deflation_s=10,
                ipc_session_min=45,
                ipc_sessions_per_day=1,
                stockings="flat-knit class 2",
            ),
            actor=clinician,
        )
        for limb in Limb:
            affected = limb == demo.affected
            mu_kpa, k_m2 = affected_values if affected else HEALTHY
            seed += 1
            _, run = store_and_queue(
                session=session,
                store=store,
                visit_id=visit.id,
                upload=Upload(
                    data=demo_recording_bytes(mu_kpa, k_m2, affected=affected, seed=seed),
                    filename=f"{demo.study_code}-visit{number + 1}-{limb.value}.csv",
                    limb=limb,
                    affected=affected,
                    parameters=AnalysisParameters(
                        circumference_mm=CIRCUMFERENCE_MM[affected],
                        r0_mm=R0_MM,
                        test=ChamberTest.TWO_CHAMBER,
                    ),
                    gauge_site_cm=10.0,
                ),
                actor=clinician,
            )
            run_ids.append(run.id)
    return run_ids


def seed_demo_users(settings: Settings) -> None:
    """Create the demo users unless they exist (a second)."""
    with session_factory(settings.database_url)() as session:
        if find_user_by_email(session=session, email=DEMO_USERS[0].email) is not None:
            return
        users = {
            demo.role: create_user(
                session=session,
                data=UserCreate(
                    email=demo.email, name=demo.name, roles=[demo.role], password=demo.password
                ),
                actor=None,
            )
            for demo in DEMO_USERS
        }
        # The first clinician is the bootstrap; the demo clinician confirms the therapist.
        for user in users.values():
            if user.proposed_roles:
                decide_proposal(
                    session=session, user_id=user.id, clinician=users[Role.CLINICIAN], confirm=True
                )


def demo_patients_pending(settings: Settings) -> bool:
    """Whether the demo patients are still to be seeded (once: a file records that they were)."""
    return not (settings.data_dir / DEMO_SEEDED_MARKER).exists()


def seed_demo_patients(settings: Settings) -> list[int]:
    """The demo patients with their visits and recordings, synthesised (some seconds, which
    the first start spends in the background); return the analysis runs queued.

    A seeding cut short (the server stopped) goes on at the next start with the patients
    still missing; once all are there it is never done again.
    """
    if not demo_patients_pending(settings):
        return []
    store = RawFileStore(settings.data_dir)
    with session_factory(settings.database_url)() as session:
        clinician = find_user_by_email(session=session, email=DEMO_USERS[0].email)
        if clinician is None:
            raise LookupError("the demo users are seeded before their patients")
        seeded = set(session.scalars(select(Patient.study_code)))
        run_ids = []
        for number, demo in enumerate(DEMO_PATIENTS):
            if demo.study_code not in seeded:
                run_ids += _seed_patient(session, store, demo, clinician, seed=100 * number)
    (settings.data_dir / DEMO_SEEDED_MARKER).write_text("the demo clinic was seeded\n")
    return run_ids


def seed_demo_clinic(settings: Settings) -> list[int]:
    """Create the demo clinic unless it exists; return the analysis runs it queued."""
    seed_demo_users(settings)
    return seed_demo_patients(settings)


def print_demo_credentials() -> None:
    print("Demo clinic users (embedded mode only; these passwords are public):")
    for demo in DEMO_USERS:
        print(f"  {demo.role.value:<10} {demo.email:<28} password: {demo.password}")
