"""The graph's two Fast DDS profiles: config/fastdds_loopback.xml (LOCALHOST, the default) is
config/fastdds.xml (every other range) plus loopback-only UDP transports, and nothing else differs."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
NS = "{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}"
TRANSPORT_TAGS = {
    "transport_descriptors",
    "userTransports",
    "useBuiltinTransports",
    "metatrafficUnicastLocatorList",
    "initialPeersList",
}


def _tree(name: str) -> ET.Element:
    return ET.parse(ROOT / "config" / name).getroot()


def _without_transports(element: ET.Element) -> tuple:
    """The element as nested tuples (tag, text, children), transport settings left out."""
    children = tuple(
        _without_transports(child) for child in element if child.tag.removeprefix(NS) not in TRANSPORT_TAGS
    )
    return element.tag, (element.text or "").strip(), tuple(sorted(element.attrib.items())), children


def test_the_loopback_profile_is_the_common_profile_plus_its_transports() -> None:
    assert _without_transports(_tree("fastdds_loopback.xml")) == _without_transports(_tree("fastdds.xml"))


def test_the_loopback_profile_has_only_udp_on_127_0_0_1_and_no_multicast() -> None:
    root = _tree("fastdds_loopback.xml")
    descriptors = root.findall(f"{NS}transport_descriptors/{NS}transport_descriptor")
    assert [d.findtext(f"{NS}type") for d in descriptors] == ["UDPv4"]
    assert [a.text for a in descriptors[0].findall(f"{NS}interfaceWhiteList/{NS}address")] == ["127.0.0.1"]
    rtps = root.find(f"{NS}participant/{NS}rtps")
    assert rtps.findtext(f"{NS}useBuiltinTransports") == "false"  # no SHM, no default UDP on every interface
    assert [t.text for t in rtps.findall(f"{NS}userTransports/{NS}transport_id")] == [
        descriptors[0].findtext(f"{NS}transport_id")
    ]
    builtin = rtps.find(f"{NS}builtin")
    assert builtin.find(f"{NS}metatrafficMulticastLocatorList") is None
    for tag in ("metatrafficUnicastLocatorList", "initialPeersList"):
        assert [a.text for a in builtin.findall(f"{NS}{tag}/{NS}locator/{NS}udpv4/{NS}address")] == ["127.0.0.1"], tag


def test_the_common_profile_sets_no_transport() -> None:
    assert not any(e.tag.removeprefix(NS) in TRANSPORT_TAGS for e in _tree("fastdds.xml").iter())
