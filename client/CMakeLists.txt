# libkvpclient (HTTP), kvpctl, libkvpdriver (DDS) (see README.md).
