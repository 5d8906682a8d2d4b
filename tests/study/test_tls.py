"""A study's scheduler over TLS, and the warning about a plain one on another machine.

Facts checked:
- against a scheduler and two workers started on 127.0.0.1 with TLS certificates (made here
  with openssl), ``tibpm sweep`` with the client's certificates runs and writes the same record
  as the sweep on a plain LocalCluster;
- a client without certificates, with another CA's certificate, or on ``tcp://`` is refused:
  ``tibpm sweep`` exits 2 with one clear line and no traceback;
- the LocalCluster (scheduler, workers, dashboard) listens on 127.0.0.1 only;
- missing TLS files, and TLS files without a ``tls://`` scheduler, are errors that name them;
- a plain (``tcp://``) scheduler address that is not on loopback is warned about once, from
  the address alone, before any connection (the client is replaced: nothing is reached).
Every address connected to here is 127.0.0.1.
"""

import shutil
import subprocess
import time

import numpy as np
import pytest

pytest.importorskip("distributed")

from test_study import TIMEOUT, _dask, _free_port, _stop  # noqa: E402

from tibpm.cli.main import main  # noqa: E402
from tibpm.study import cluster  # noqa: E402

SWEEP = ["sweep", "free_vibration", "--over", "run.stretch=0.01,0.02", "--quiet",
         "--timeout", str(TIMEOUT)]


def _certificate(folder, name: str) -> tuple[str, str]:
    """A self-signed certificate (its own CA) and its key, PEM files in ``folder``."""
    pem, key = folder / f"{name}.pem", folder / f"{name}.key"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout",
                    str(key), "-out", str(pem), "-days", "2", "-subj", f"/CN={name}"],
                   check=True, capture_output=True, timeout=60)
    return str(pem), str(key)


@pytest.fixture(scope="module")
def tls_cluster(tmp_path_factory):
    """(address, CA = certificate, key): a TLS scheduler and two workers on 127.0.0.1."""
    if shutil.which("openssl") is None:
        pytest.skip("openssl is not installed")
    pem, key = _certificate(tmp_path_factory.mktemp("tls"), "cluster")
    tls = ["--tls-ca-file", pem, "--tls-cert", pem, "--tls-key", key]
    port = _free_port()
    address = f"tls://127.0.0.1:{port}"
    procs = [_dask("scheduler", "--protocol", "tls", "--host", "127.0.0.1", "--port",
                   str(port), "--no-dashboard", *tls)]
    procs.append(_dask("worker", address, "--nworkers", "2", "--nthreads", "1",
                       "--no-dashboard", "--preload", "tibpm.study.worker", *tls))
    try:
        yield address, pem, key
    finally:
        for p in reversed(procs):
            _stop(p)


def _variables(path) -> dict:
    import xarray as xr

    with xr.open_dataset(path) as ds:
        return {name: ds[name].values for name in [*ds.data_vars, *ds.coords]}


def test_tls_sweep_equals_the_local_cluster_sweep(tls_cluster, tmp_path, capsys):
    """Planted fault: connect() without security=... (a plain client) makes this exit 2."""
    address, pem, key = tls_cluster
    tls = ["--tls-ca-file", pem, "--tls-cert", pem, "--tls-key", key]
    rc = main([*SWEEP, "--scheduler", address, *tls, "--out", str(tmp_path / "tls")])
    err = capsys.readouterr().err
    assert rc == 0, err
    assert "warning" not in err
    assert main([*SWEEP, "--workers", "2", "--out", str(tmp_path / "local")]) == 0
    got = _variables(tmp_path / "tls" / "free_vibration_sweep.nc")
    want = _variables(tmp_path / "local" / "free_vibration_sweep.nc")
    assert sorted(got) == sorted(want) and "mean_bond_strain" in got
    for name in want:
        np.testing.assert_array_equal(got[name], want[name], err_msg=name)


def test_batch_calibrate_over_tls(tls_cluster, tmp_path, capsys):
    """Planted fault: calibrate_batch's main without the --tls-* files exits 2."""
    from tibpm.analysis import viscoelastic as ve

    address, pem, key = tls_cluster
    w = np.geomspace(0.6, 632.4, 12)
    data = tmp_path / "m1.csv"
    data.write_text("omega [rad/s], G' [Pa], G'' [Pa]\n" + "".join(
        f"{a!r}, {b!r}, {c!r}\n" for a, b, c in zip(*map(
            lambda v: [float(x) for x in v], (w, *ve.moduli("maxwell", ve.MATERIAL_1, w))))))
    rc = main(["calibrate", str(data), "--law", "maxwell", "--beta", "0.5", "--quiet",
               "--scheduler", address, "--tls-ca-file", pem, "--tls-cert", pem,
               "--tls-key", key, "--out-dir", str(tmp_path / "cal"), "--timeout", str(TIMEOUT)])
    assert rc == 0, capsys.readouterr().err
    assert (tmp_path / "cal" / "m1.toml").is_file()


@pytest.mark.parametrize("how", ["no certificates", "another CA", "plain tcp"])
def test_a_client_without_the_certificates_is_refused(tls_cluster, how, tmp_path, capsys,
                                                      monkeypatch):
    """Planted fault: _scheduler_client that lets the connection's OSError through fails
    this with a traceback."""
    address, pem, _ = tls_cluster
    monkeypatch.setattr("tibpm.study.cluster.CONNECT_TIMEOUT_S", 4.0)
    if how == "another CA":
        other, other_key = _certificate(tmp_path, "stranger")
        options = ["--scheduler", address, "--tls-ca-file", pem, "--tls-cert", other,
                   "--tls-key", other_key]
    elif how == "plain tcp":
        options = ["--scheduler", address.replace("tls://", "tcp://")]
    else:
        options = ["--scheduler", address]
    t0 = time.perf_counter()
    rc = main([*SWEEP, *options, "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "Traceback" not in err and err.startswith("tibpm: error: --scheduler ")
    assert len(err.strip().splitlines()) == 1
    assert time.perf_counter() - t0 < 30
    if how == "no certificates":
        assert "needs --tls-ca-file and --tls-cert" in err
    elif how == "another CA":
        assert "no TLS connection" in err and "refused these certificates" in err
    assert not (tmp_path / "out").exists()


def test_bad_tls_files_are_named(tmp_path, capsys):
    """Planted fault: without the TLS-context check in client_security the missing file is
    only found on connecting (no scheduler here: that would be 'no TLS connection')."""
    missing = str(tmp_path / "missing.pem")
    rc = main([*SWEEP, "--scheduler", "tls://127.0.0.1:1", "--tls-ca-file", missing,
               "--tls-cert", missing, "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and f"--tls-ca-file {missing}" in err and "not a usable" in err
    rc = main([*SWEEP, "--tls-cert", missing, "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and f"--tls-cert {missing}: no --scheduler is a tls:// address" in err
    rc = main([*SWEEP, "--scheduler", "tcp://127.0.0.1:1", "--tls-cert", missing,
               "--out", str(tmp_path)])
    assert rc == 2 and "--scheduler tcp://127.0.0.1:1 is not a tls://" in capsys.readouterr().err
    rc = main(["calibrate", "a.csv", "b.csv", "--law", "maxwell", "--tls-key", missing])
    err = capsys.readouterr().err
    assert rc == 2 and f"--tls-key {missing}: no --scheduler is a tls:// address" in err


def test_the_local_cluster_listens_on_loopback_only():
    """Planted faults: the LocalCluster started with host="0.0.0.0", or its dashboard on
    ":0", fails this."""
    with cluster.connect(None, workers=1, timeout=TIMEOUT) as client:
        info = client.scheduler_info()
        addresses = [client.scheduler.address, *info["workers"]]
        dashboard = client.cluster.scheduler.http_server.address
    assert all(a.startswith("tcp://127.0.0.1:") for a in addresses), addresses
    assert dashboard in ("127.0.0.1", "localhost"), dashboard


def test_dask_configuration_gives_the_tls_files(tmp_path):
    """Planted fault: client_security that reads only its arguments raises here."""
    import dask

    if shutil.which("openssl") is None:
        pytest.skip("openssl is not installed")
    pem, key = _certificate(tmp_path, "configured")
    with dask.config.set({"distributed.comm.tls.ca-file": pem,
                          "distributed.comm.tls.client.cert": pem,
                          "distributed.comm.tls.client.key": key}):
        security = cluster.client_security("tls://127.0.0.1:1")
    assert (security.tls_ca_file, security.tls_client_cert, security.tls_client_key) == (
        pem, pem, key)
    assert security.require_encryption


# ----------------------------------------------------------------------------- the warning
@pytest.mark.parametrize("address", ["tcp://10.0.0.7:8786", "HEAD:8786", "ws://head:8786",
                                     "tcp://[2001:db8::1]:8786", "tcp://0.0.0.0:8786"])
def test_a_plain_scheduler_on_another_machine_is_a_risk(address):
    """Planted fault: a plain_scheduler_risk that returns None for every address fails this."""
    risk = cluster.plain_scheduler_risk(address)
    assert risk and risk.startswith(f"--scheduler {address}: plain ")
    assert "--tls-ca-file" in risk and "run any Python" in risk


@pytest.mark.parametrize("address", ["tls://10.0.0.7:8786", "tcp://127.0.0.1:8786",
                                     "localhost:8786", "tcp://[::1]:8786", "127.8.9.1:1",
                                     "inproc://10.0.0.7/1/2"])
def test_tls_or_loopback_is_no_risk(address):
    """Planted fault: a plain_scheduler_risk that warns on every address fails this."""
    assert cluster.plain_scheduler_risk(address) is None


def test_the_warning_comes_once_before_any_connection(tmp_path, capsys, monkeypatch):
    """The client is replaced by one that records what was printed before it was asked to
    connect, and refuses: nothing is reached. Planted fault: warn_if_plain called after the
    client is made (or not at all) fails this."""
    import distributed

    address = "tcp://192.0.2.1:8786"            # TEST-NET-1: never connected here
    seen = []

    def refusing_client(*args, **kwargs):
        seen.append(capsys.readouterr().err)
        raise OSError("no connection in this test")

    monkeypatch.setattr(distributed, "Client", refusing_client)
    monkeypatch.setattr(cluster, "_warned_addresses", set())
    for _ in range(2):
        assert main([*SWEEP, "--scheduler", address, "--out", str(tmp_path)]) == 2
    assert len(seen) == 2
    assert seen[0].count("tibpm: warning: --scheduler tcp://192.0.2.1:8786: plain tcp://") == 1
    assert "warning" not in seen[1]            # once
    assert "no scheduler answered" in capsys.readouterr().err
