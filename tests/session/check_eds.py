#!/usr/bin/python3
"""Reads a session's ins.eds as the INI file CiA 306 defines (Python's configparser, not the
rig's code) and checks it against the object dictionary of ICD B: every object and sub-index
with its data type and access, and the structure (SubNumber, the object lists).

  /usr/bin/python3 check_eds.py SESSION_DIR/ins.eds
"""
import configparser
import sys

U8, U16, U32, I32 = "0x0005", "0x0006", "0x0007", "0x0004"
ICD = {  # index/sub -> (data type, access) as ICD B's table gives them
    "1000": (U32, "ro"), "1001": (U8, "ro"), "1010sub1": (U32, "rw"), "1011sub1": (U32, "rw"),
    "1017": (U16, "rw"), "1018sub1": (U32, "ro"), "1018sub2": (U32, "ro"),
    "1018sub3": (U32, "ro"), "1018sub4": (U32, "ro"), "1800sub5": (U16, "rw"),
    "2100sub1": (I32, "rw"), "2100sub2": (I32, "rw"), "2100sub3": (I32, "rw"),
    "2100sub4": (U8, "rw"), "2100sub5": (U32, "ro"), "2101sub1": (I32, "ro"),
    "2101sub2": (I32, "ro"), "2101sub3": (I32, "ro"), "2101sub4": (U8, "ro"),
    "2200sub1": (I32, "rw"), "1804sub5": (U16, "rw"),
}
# The sensor calibration blocks: n values (i32), the enable (u8), the stored CRC (u32, pending only).
for index, n in (("2110", 15), ("2120", 12)):
    active = "%04X" % (int(index, 16) + 1)
    for sub in range(1, n + 1):
        ICD["%ssub%d" % (index, sub)] = (I32, "rw")
        ICD["%ssub%d" % (active, sub)] = (I32, "ro")
    ICD["%ssub%d" % (index, n + 1)] = (U8, "rw")
    ICD["%ssub%d" % (active, n + 1)] = (U8, "ro")
    ICD["%ssub%d" % (index, n + 2)] = (U32, "ro")
eds = configparser.ConfigParser()
eds.optionxform = str
eds.read(sys.argv[1])
failures = []
for key, (dtype, access) in ICD.items():
    if not eds.has_section(key):
        failures.append("no object " + key)
        continue
    got = (eds[key].get("DataType"), eds[key].get("AccessType"))
    if got != (dtype, access):
        failures.append("%s: %s, the ICD says %s" % (key, got, (dtype, access)))
listed = set()
for group in ["MandatoryObjects", "OptionalObjects", "ManufacturerObjects"]:
    for i in range(1, int(eds[group]["SupportedObjects"]) + 1):
        index = eds[group][str(i)][2:].upper()
        listed.add(index)
        subs = [s for s in eds.sections() if s.upper().startswith(index + "SUB")]
        if subs and len(subs) != int(eds[index]["SubNumber"]):
            failures.append("%s: SubNumber %s, %d sub-indices" % (index, eds[index]["SubNumber"],
                                                                  len(subs)))
for key in ICD:
    if key[:4] not in listed:
        failures.append("object %s is not in an object list" % key[:4])
if eds["DeviceInfo"].get("NrOfTXPDO") != "8":
    failures.append("NrOfTXPDO is not 8 (four attitude frames, four raw IMU frames)")
for f in failures:
    print("FAIL:", f)
print("ins.eds: %d objects of ICD B checked, %d failures" % (len(ICD), len(failures)))
sys.exit(1 if failures else 0)
